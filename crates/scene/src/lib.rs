//! The lightprop scene model, shared by the GPU renderer and the CPU reference.
//!
//! A [`Scene`] is read from a RON file ([`Scene::load`]) or built in code. It holds physical
//! quantities (irradiance, intensity, radiance, extinction per world unit) so that the same
//! file renders the same picture in every renderer. [`Medium`] is the evaluated form of the
//! scene's volumes: one trilinearly sampled extinction/albedo field over the union of boxes.

mod camera;
mod composite_meshes;
mod error;
mod gltf_mesh;
mod gltf_scene;
mod grid;
mod light;
mod medium;
mod mesh;
mod noise;
mod obj;
mod phase;
mod ply;
mod procedural;
mod shading;
mod shapes;
mod spec;
mod transfer;
mod volume_file;

pub use camera::{Camera, CameraRay};
pub use error::SceneError;
pub use gltf_scene::GltfImport;
pub use grid::{BRICK_SIZE, BrickGrid, DensityGrid, GridData};
pub use light::{Light, LightSample, SpotTexture, spot_cone_at_uv, spot_frame};
pub use medium::{MAX_VOLUMES, Medium, MediumSample, VolumeInstance};
pub use mesh::{Material, MeshSource, MeshSpec, Transform, TriMesh};
pub use obj::parse_obj;
pub use phase::henyey_greenstein;
pub use procedural::{ProceduralKind, ProceduralSpec, SlabAxis};
pub use shading::Shading;
pub use shapes::revolve;
pub use spec::{Aabb, DEFAULT_SCENE_NAME, DEFAULT_SCENE_RON, Scene, VolumeData, VolumeSpec};
pub use transfer::{MAX_TF_POINTS, TransferFunction};
pub use volume_file::{
    Endian, LoadedVolume, Normalize, RawLayout, ScalarType, VolumeFormat, read_raw_volume,
    read_volume_file, volume_file_parts,
};
