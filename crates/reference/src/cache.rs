//! Reference images cached on disk by a content hash of everything that determines them.
use crate::error::ReferenceError;
use crate::integrator::Mode;
use crate::render::{RenderSettings, StopReason, render};
use indicatif::ProgressBar;
use lightprop_metrics::HdrImage;
use lightprop_scene::{Light, Medium, Scene};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Bump when the renderer's output for the same input changes (estimators, sampling,
/// file layout), so stale images are not reused.
pub const CACHE_FORMAT_VERSION: u32 = 1;

/// A hash of the sources that make the reference's images (this crate's and the scene
/// crate's, by `build.rs`): part of every cache key, so a changed path tracer or optical
/// model never reuses an older build's truths, whether or not anyone bumped
/// [`CACHE_FORMAT_VERSION`].
pub const SOURCE_HASH: &str = env!("LIGHTPROP_REFERENCE_SOURCE_HASH");

/// 64-bit FNV-1a: stable across Rust versions and platforms, unlike std's DefaultHasher.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Feed bytes.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    /// Feed one field: its length, then its bytes, so field boundaries are unambiguous.
    pub fn field(&mut self, bytes: &[u8]) {
        self.write(&(bytes.len() as u64).to_le_bytes());
        self.write(bytes);
    }
    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// What a cached reference was rendered from and how good it is (the `<hash>.ron` file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CacheEntry {
    pub format_version: u32,
    pub key: String,
    pub scene: String,
    pub mode: Mode,
    pub width: u32,
    pub height: u32,
    pub spp_requested: u32,
    pub spp_done: u32,
    pub seed: u64,
    pub max_depth: u32,
    /// The limit on surface bounces (`None`: full transport).
    #[serde(default)]
    pub surface_bounces: Option<u32>,
    pub target_rel_error: Option<f32>,
    pub stopped_by: StopReason,
    pub mean_rel_std_error: f32,
    pub elapsed_s: f64,
    pub paths_per_sec: f64,
}

/// A reference image with its metadata; `from_cache` says whether it was read back.
#[derive(Clone, Debug)]
pub struct CachedReference {
    pub image: HdrImage,
    pub entry: CacheEntry,
    pub from_cache: bool,
}

/// A folder of `<hash>.exr` + `<hash>.ron` reference images.
#[derive(Clone, Debug)]
pub struct ReferenceCache {
    dir: PathBuf,
}

impl ReferenceCache {
    /// A cache in `dir` (created on first write).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        ReferenceCache { dir: dir.into() }
    }

    /// `$LIGHTPROP_CACHE` if set, else `target/lightprop-cache/reference` under the current
    /// directory.
    pub fn default_dir() -> PathBuf {
        std::env::var_os("LIGHTPROP_CACHE")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("target/lightprop-cache/reference"))
    }

    /// The cache in [`ReferenceCache::default_dir`].
    pub fn with_default_dir() -> Self {
        ReferenceCache::new(Self::default_dir())
    }

    /// The cache folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The content hash of a scene and the settings that determine the image: the scene
    /// as RON, the bytes of every OBJ, volume file and spot texture it uses, mode, size, spp,
    /// seed, max depth, the limit on surface bounces, error target, [`CACHE_FORMAT_VERSION`] and [`SOURCE_HASH`]. The time budget is not part of it: renders that
    /// stop on time are not cached.
    pub fn key(scene: &Scene, settings: &RenderSettings) -> Result<String, ReferenceError> {
        let mut h = Fnv1a::default();
        h.field(b"lightprop-reference");
        h.field(&CACHE_FORMAT_VERSION.to_le_bytes());
        h.field(SOURCE_HASH.as_bytes());
        let ron = ron::to_string(scene).map_err(|e| ReferenceError::InvalidSettings {
            field: "scene",
            message: format!("cannot serialize the scene for hashing: {e}"),
        })?;
        h.field(ron.as_bytes());
        for m in &scene.meshes {
            for path in m.source.files(&scene.base_dir) {
                let bytes = std::fs::read(&path).map_err(|e| ReferenceError::io(path, e))?;
                h.field(&bytes);
            }
        }
        for v in &scene.volumes {
            for path in v.data.files(&scene.base_dir, &scene.source_name)? {
                let bytes = std::fs::read(&path).map_err(|e| ReferenceError::io(path, e))?;
                h.field(&bytes);
            }
        }
        for l in &scene.lights {
            if let Light::Spot {
                texture: Some(rel), ..
            } = l
            {
                let path = scene.base_dir.join(rel);
                let bytes = std::fs::read(&path).map_err(|e| ReferenceError::io(path, e))?;
                h.field(&bytes);
            }
        }
        h.field(settings.mode.to_string().as_bytes());
        h.field(&settings.width.to_le_bytes());
        h.field(&settings.height.to_le_bytes());
        h.field(&settings.spp.to_le_bytes());
        h.field(&settings.seed.to_le_bytes());
        h.field(&settings.max_depth.to_le_bytes());
        h.field(
            &settings
                .surface_bounces
                .map_or(u64::MAX, u64::from)
                .to_le_bytes(),
        );
        h.field(
            &settings
                .target_rel_error
                .map_or(u32::MAX, f32::to_bits)
                .to_le_bytes(),
        );
        Ok(format!("{:016x}", h.finish()))
    }

    fn paths(&self, key: &str) -> (PathBuf, PathBuf) {
        (
            self.dir.join(format!("{key}.exr")),
            self.dir.join(format!("{key}.ron")),
        )
    }

    /// The cached entry for this key, if both files are present and readable.
    pub fn get(&self, key: &str) -> Option<CachedReference> {
        let (exr, meta) = self.paths(key);
        let entry: CacheEntry = ron::from_str(&std::fs::read_to_string(&meta).ok()?).ok()?;
        if entry.format_version != CACHE_FORMAT_VERSION || entry.key != key {
            return None;
        }
        let image = HdrImage::read_exr(&exr).ok()?;
        (image.width == entry.width && image.height == entry.height).then_some(CachedReference {
            image,
            entry,
            from_cache: true,
        })
    }

    /// Read the reference from the cache, or render and store it. Unreadable or stale cache
    /// files count as a miss and are overwritten.
    pub fn get_or_render(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        progress: Option<&ProgressBar>,
    ) -> Result<CachedReference, ReferenceError> {
        settings.validate()?;
        let key = Self::key(scene, settings)?;
        if let Some(hit) = self.get(&key) {
            return Ok(hit);
        }
        let medium = Medium::from_scene(scene)?;
        let out = render(scene, &medium, settings, progress)?;
        let entry = CacheEntry {
            format_version: CACHE_FORMAT_VERSION,
            key: key.clone(),
            scene: scene.source_name.clone(),
            mode: settings.mode,
            width: settings.width,
            height: settings.height,
            spp_requested: settings.spp,
            spp_done: out.spp_done,
            seed: settings.seed,
            max_depth: settings.max_depth,
            surface_bounces: settings.surface_bounces,
            target_rel_error: settings.target_rel_error,
            stopped_by: out.stopped_by,
            mean_rel_std_error: out.mean_rel_std_error,
            elapsed_s: out.elapsed.as_secs_f64(),
            paths_per_sec: out.paths_per_sec,
        };
        if out.stopped_by != StopReason::TimeBudget {
            self.store(&key, &out.image, &entry)?;
        }
        Ok(CachedReference {
            image: out.image,
            entry,
            from_cache: false,
        })
    }

    fn store(&self, key: &str, image: &HdrImage, entry: &CacheEntry) -> Result<(), ReferenceError> {
        std::fs::create_dir_all(&self.dir).map_err(|e| ReferenceError::io(&self.dir, e))?;
        let (exr, meta) = self.paths(key);
        // Written atomically (temporary file, fsync, rename): a crash never leaves a
        // half-written entry under the real name.
        image.write_exr(&exr)?;
        let text =
            ron::ser::to_string_pretty(entry, ron::ser::PrettyConfig::default()).map_err(|e| {
                ReferenceError::CacheEntry {
                    path: meta.clone(),
                    message: e.to_string(),
                }
            })?;
        lightprop_io::write_file(&meta, text.as_bytes(), true)
            .map_err(lightprop_metrics::MetricsError::from)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_source_hash_covers_the_current_sources() {
        let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        assert_eq!(
            SOURCE_HASH,
            crate::source_hash::source_hash(here),
            "the build's hash of the reference and scene sources is not the tree's"
        );
        assert_ne!(
            crate::source_hash::source_hash(&here.join("no-such-dir")),
            SOURCE_HASH
        );
    }

    #[test]
    fn the_key_tells_the_surface_bounce_limits_apart() {
        let scene = lightprop_scene::Scene::default_scene();
        let full = RenderSettings::default();
        let key = |surface_bounces| {
            ReferenceCache::key(
                &scene,
                &RenderSettings {
                    surface_bounces,
                    ..full.clone()
                },
            )
            .unwrap()
        };
        assert_eq!(key(None), ReferenceCache::key(&scene, &full).unwrap());
        assert_ne!(key(None), key(Some(0)));
        assert_ne!(key(Some(0)), key(Some(1)));
        assert_ne!(
            key(Some(0)),
            key(Some(u32::MAX)),
            "u32::MAX is not `no limit`"
        );
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        let hash = |s: &[u8]| {
            let mut h = Fnv1a::default();
            h.write(s);
            h.finish()
        };
        assert_eq!(hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(hash(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
