//! `SurfaceBounce`: light bounced once off opaque surfaces, returned to the medium through the
//! two-stream model's back stream (beyond the paper).
//!
//! With the node in a pipeline the prepass keeps, per light ray, its first opaque hit's albedo
//! times the cosine to the light (`light_albedo`), and `ScatterPropagate` follows each back
//! window on to that hit: the direct light and the forward stream reaching it are reflected
//! (Lambertian), and what returns toward the light through the medium joins the back channel
//! B. The eye shades B in the medium, and B's forward share turns into the scattered channel,
//! so the bounced light also lights the medium on its way down again and, through it, the
//! surfaces below. Surfaces are not lit by other surfaces' bounce (that needs light that
//! leaves the light rays' tubes sideways).

use crate::model::ScatterModel;
use lightprop_frame_graph::{
    BuildContext, Datum, ParamError, Pass, PassError, PassErrorKind, PassScope, PassType,
    PrepareContext, PreparedPass, RecordContext, Slot, UpdateContext,
};
use lightprop_slicing::features;
use serde::Deserialize;

/// Most medium samples from the back window's end to a surface beyond it.
pub const MAX_TAIL: u32 = 32;

/// Parameters of `SurfaceBounce`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceBounceParams {
    /// Medium samples along the light ray from the back window's end to a surface beyond it,
    /// through which the light reaching the surface and its reflection are attenuated
    /// (1..=32; default 4).
    #[serde(default = "default_tail")]
    pub tail: u32,
}

fn default_tail() -> u32 {
    4
}

impl Default for SurfaceBounceParams {
    fn default() -> Self {
        SurfaceBounceParams {
            tail: default_tail(),
        }
    }
}

/// This frame's surface bounce (a `SurfaceBounce` node's), read by `ScatterPropagate`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceBounceModel {
    /// Medium samples from the back window's end to a surface beyond it.
    pub tail: u32,
}

impl Datum for SurfaceBounceModel {
    const PRODUCER: &'static str = "a SurfaceBounce node";
}

/// The surface-bounce node: checks that the scattering model has the back stream the bounce
/// returns through, and hands its constants to the propagation.
pub struct SurfaceBounce {
    tail: u32,
}

impl PassType for SurfaceBounce {
    const NAME: &'static str = "SurfaceBounce";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "light bounced once off opaque surfaces, returned to the medium \
                                   through the two-stream model's back stream";
    type Params = SurfaceBounceParams;
    const REQUIRES: &'static [(&'static str, &'static str)] = &[
        (
            features::SCATTERING,
            "add the model whose back stream carries the bounced light, a Scattering node in the \
             frame list, e.g. `Node(name: \"scattering\", pass: Scattering(model: \
             Cone(back_window: 8)))`",
        ),
        (
            features::POLYGON_SHADOWS,
            "add the meshes' light-space maps the bounce starts from, a \
             `PolygonPrepass(shadows: true)` node in the frame list",
        ),
    ];

    fn new(params: SurfaceBounceParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        if !(1..=MAX_TAIL).contains(&params.tail) {
            return Err(ParamError::new(
                "tail",
                format!("{} must lie in 1..={MAX_TAIL} medium samples", params.tail),
            ));
        }
        Ok(SurfaceBounce { tail: params.tail })
    }

    fn provides(_: &SurfaceBounceParams) -> Vec<&'static str> {
        vec![features::SURFACE_BOUNCE]
    }
}

impl Pass for SurfaceBounce {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::consume::<ScatterModel>("scatter_model"),
            Slot::produce::<SurfaceBounceModel>("surface_bounce"),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(SurfaceBounce { tail: self.tail }))
    }
}

impl PreparedPass for SurfaceBounce {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let model = ctx.get::<ScatterModel>()?;
        let streams = model
            .cone
            .as_ref()
            .is_some_and(|c| c.streams && c.window > 1);
        if !streams {
            return Err(PassError::of(
                PassErrorKind::Input,
                format!(
                    "SurfaceBounce returns the bounced light through the two-stream model's back \
                     stream, but the Scattering node runs {}: choose `model: Cone(back_window: \
                     8)` (the default energy, Streams, with a back window of at least 2) or \
                     remove the SurfaceBounce node",
                    model.description
                ),
            ));
        }
        ctx.put(SurfaceBounceModel { tail: self.tail })
    }

    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}
