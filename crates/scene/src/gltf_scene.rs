//! A glTF file's cameras and KHR_lights_punctual lights as the scene's (`gltf:` in a scene
//! file). Cameras look along their node's -Z with +Y up; lights shine along their node's -Z.
//! Nodes are placed by their world matrices, as meshes are ([`crate::gltf_mesh::world_nodes`]).
//! Photometric intensities (lux for directional lights, candela for point and spot lights)
//! are taken as the scene's irradiance and intensity, times `light_scale`.

use crate::camera::Camera;
use crate::error::SceneError;
use crate::gltf_mesh::{error, read_gltf, world_nodes};
use crate::light::Light;
use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

fn yes() -> bool {
    true
}

fn one() -> f32 {
    1.0
}

/// What a scene takes from a glTF file (`gltf: (path: "room.glb")`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GltfImport {
    /// The `.gltf` or `.glb` file, relative to the scene file's folder.
    pub path: String,
    /// Which of the file's cameras (its index in `cameras`) becomes the scene's camera when
    /// the scene gives none; `None` takes no camera.
    #[serde(default = "first")]
    pub camera: Option<usize>,
    /// Whether the file's lights join the scene's.
    #[serde(default = "yes")]
    pub lights: bool,
    /// Multiplies every light's intensity (lux or candela) into the scene's units.
    #[serde(default = "one")]
    pub light_scale: f32,
}

fn first() -> Option<usize> {
    Some(0)
}

/// A node's world position and the world direction of its local -Z and +Y.
fn frame(world: &Mat4) -> (Vec3, Vec3, Vec3) {
    let eye = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
    let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
    (eye, forward, up)
}

/// The camera with index `index` of the glTF file at `path`, placed by the first node that
/// uses it.
pub(crate) fn camera(path: &Path, index: usize) -> Result<Camera, SceneError> {
    let file = read_gltf(path)?;
    let count = file.document.cameras().count();
    let node = world_nodes(&file.document)
        .into_iter()
        .find(|(n, _)| n.camera().is_some_and(|c| c.index() == index));
    let Some((node, world)) = node else {
        return Err(error(
            path,
            if index < count {
                format!(
                    "`cameras[{index}]` is not used by any node of the scene, so it has no place; \
                     attach it to a node or pick another camera"
                )
            } else {
                format!(
                    "the file has {count} camera(s), so there is no `cameras[{index}]`; pick one \
                     below {count} or set `camera: None`"
                )
            },
        ));
    };
    let (eye, forward, up) = frame(&world);
    if forward == Vec3::ZERO || up == Vec3::ZERO || !eye.is_finite() {
        return Err(error(
            path,
            format!(
                "`nodes[{}]` places `cameras[{index}]` with a degenerate matrix",
                node.index()
            ),
        ));
    }
    let target = eye + forward;
    let camera = node.camera().expect("found by its camera");
    Ok(match camera.projection() {
        ::gltf::camera::Projection::Perspective(p) => Camera::Perspective {
            eye,
            target,
            up,
            fov_y_deg: p.yfov().to_degrees(),
        },
        ::gltf::camera::Projection::Orthographic(o) => Camera::Orthographic {
            eye,
            target,
            up,
            height: 2.0 * o.ymag(),
        },
    })
}

/// Every KHR_lights_punctual light the glTF file's scene places, times `scale`.
pub(crate) fn lights(path: &Path, scale: f32) -> Result<Vec<Light>, SceneError> {
    let file = read_gltf(path)?;
    let mut out = Vec::new();
    for (node, world) in world_nodes(&file.document) {
        let Some(light) = node.light() else {
            continue;
        };
        let (position, direction, _) = frame(&world);
        let power = Vec3::from_array(light.color()) * light.intensity() * scale;
        if !(power.is_finite() && power.min_element() >= 0.0) {
            return Err(error(
                path,
                format!(
                    "`KHR_lights_punctual.lights[{}]`: color times intensity times light_scale \
                     is {power}; it must be finite and not negative",
                    light.index()
                ),
            ));
        }
        use ::gltf::khr_lights_punctual::Kind;
        out.push(match light.kind() {
            Kind::Directional => Light::Directional {
                direction,
                irradiance: power,
            },
            Kind::Point => Light::Point {
                position,
                intensity: power,
                falloff: true,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => Light::Spot {
                position,
                direction,
                intensity: power,
                outer_deg: outer_cone_angle.to_degrees(),
                inner_deg: inner_cone_angle.to_degrees(),
                falloff: true,
                texture: None,
            },
        });
    }
    Ok(out)
}
