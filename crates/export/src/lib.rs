//! Scene export to other renderers, so that lightprop can be measured against its peers on
//! the same scenes.
//!
//! [`export_mitsuba`] writes a Mitsuba 3 scene folder: `scene.xml`, the meshes as world-space
//! OBJ files, the medium baked from [`lightprop_scene::Medium::sample`] to σt and albedo
//! grids in Mitsuba's `.vol` format ([`VolGrid`]), the spot textures, `background.txt` and a
//! `README.txt` ([`ExportReport`]) that lists every parameter written and every feature that
//! Mitsuba cannot express.

mod error;
pub mod mitsuba;
mod vol;
mod xml;

pub use error::ExportError;
pub use mitsuba::{Depth, ExportReport, MitsubaOptions, export_mitsuba};
pub use vol::{VOL_HEADER_BYTES, VolGrid};
