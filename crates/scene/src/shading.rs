use serde::{Deserialize, Serialize};

/// Surface-like shading of a volume, for scanned data whose boundaries read better with
/// highlights. The GPU slicer adds it to the single-scattering colour; the reference renderer
/// does not model it, so accuracy comparisons keep it off (the default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shading {
    /// Blinn-Phong on the normalized density gradient (normal = -grad / |grad|, central
    /// differences over one voxel), weighted by `clamp(|grad| * voxel_len * gain, 0, 1)`:
    /// `albedo * diffuse * max(n.l, 0) / pi + specular * max(n.h, 0)^shininess`, times the
    /// light reaching the point (irradiance times shadow transmittance) and the slab's alpha.
    Gradient {
        #[serde(default = "default_diffuse")]
        diffuse: f32,
        #[serde(default = "default_specular")]
        specular: f32,
        #[serde(default = "default_shininess")]
        shininess: f32,
        /// Scales the gradient magnitude (per voxel, in normalized density) into the weight.
        #[serde(default = "default_gain")]
        gain: f32,
    },
}

fn default_diffuse() -> f32 {
    0.6
}
fn default_specular() -> f32 {
    0.3
}
fn default_shininess() -> f32 {
    32.0
}
fn default_gain() -> f32 {
    1.0
}

impl Shading {
    /// The four GPU parameters: diffuse, specular, shininess, gain.
    pub fn params(&self) -> [f32; 4] {
        match *self {
            Shading::Gradient {
                diffuse,
                specular,
                shininess,
                gain,
            } => [diffuse, specular, shininess, gain],
        }
    }

    /// The same shading with its gain multiplied by `k` (used when the density a texture
    /// returns is rescaled by a normalization window).
    pub fn scaled_gain(&self, k: f32) -> Shading {
        match *self {
            Shading::Gradient {
                diffuse,
                specular,
                shininess,
                gain,
            } => Shading::Gradient {
                diffuse,
                specular,
                shininess,
                gain: gain * k,
            },
        }
    }

    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let [diffuse, specular, shininess, gain] = self.params();
        for (name, v, ok) in [
            ("diffuse", diffuse, diffuse >= 0.0),
            ("specular", specular, specular >= 0.0),
            ("shininess", shininess, shininess >= 1.0),
            ("gain", gain, gain >= 0.0),
        ] {
            if !(v.is_finite() && ok) {
                let need = if name == "shininess" { ">= 1" } else { ">= 0" };
                return Err((
                    format!("{field}.{name}"),
                    format!("{v}: must be finite and {need}"),
                ));
            }
        }
        Ok(())
    }
}
