//! lightprop's interactive viewer (`lightprop view`): a window (winit, a wgpu surface, egui
//! panels through egui-wgpu) that orbits the camera, moves the lights, edits the transfer
//! function and each node's parameters live, reloads the scene and pipeline files when they
//! change on disk, and shows what every pass costs. While the view moves it renders a coarse
//! twin of the pipeline (half the slices at half the size); at rest, the pipeline itself.
//!
//! The window is a thin layer over [`Session`], which holds the scene on the device and
//! applies every change as an [`Action`]: the widgets, the mouse and a script
//! ([`script::Step`]) all go through it.

mod app;
pub mod orbit;
pub mod params;
pub mod script;
pub mod session;
mod watch;

pub use app::{ViewOptions, run};
pub use session::{Action, Session};
