//! Scripted input: a RON list of steps the viewer runs one per frame, in its window, through
//! the same handlers as the mouse and the widgets. Tests and demos use it; `--report` writes
//! what each step did and every frame's cost and memory as JSON.
//!
//! ```ron
//! [
//!     Drag(dx: 80.0, dy: 0.0, button: Primary),
//!     Do(Light(index: 0, direction: Some((0.3, -1.0, 0.2)))),
//!     Settle,
//!     Capture(path: "orbit.png"),
//!     WriteFile(path: "p.ron", text: "Pipeline(oops"),
//!     WaitReload(5.0),
//!     ExpectError("p.ron"),
//! ]
//! ```

use crate::session::Action;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A mouse button of a scripted drag, as the window maps it: primary orbits, secondary and
/// middle pan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
pub enum Button {
    Primary,
    Secondary,
    Middle,
}

/// One step of a script.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub enum Step {
    /// An action, as a widget would make it.
    Do(Action),
    /// A mouse drag over the view by `(dx, dy)` points, through the window's drag handler.
    Drag { dx: f32, dy: f32, button: Button },
    /// A scroll over the view (points; positive zooms in), through the window's handler.
    Scroll(f32),
    /// Render this many frames as they come.
    Frames(u32),
    /// Render until the view is at rest, then one frame at rest.
    Settle,
    /// `screenshot`: the state shown rendered at `size` (default: the view's) to `path`.
    Screenshot {
        path: PathBuf,
        #[serde(default)]
        size: Option<(u32, u32)>,
    },
    /// The frame on screen, written as it is, with its state files.
    Capture { path: PathBuf },
    /// Writes `text` to `path` atomically (an editor saving a watched file).
    WriteFile { path: PathBuf, text: String },
    /// Waits up to this many seconds for the file watcher to report and the reload to run.
    WaitReload(f32),
    /// Fails the script unless the error shown contains this text.
    ExpectError(String),
    /// Fails the script if an error is shown.
    ExpectNoError,
}

/// What one step did.
#[derive(Clone, Debug, Serialize)]
pub struct StepResult {
    pub step: usize,
    pub what: String,
    pub ok: bool,
    pub message: Option<String>,
    /// Milliseconds from the step's start to the first frame after it.
    pub to_frame_ms: Option<f64>,
}

/// One frame the window showed.
#[derive(Clone, Debug, Serialize)]
pub struct FrameRecord {
    pub index: usize,
    /// Wall milliseconds of the render call.
    pub render_ms: f64,
    /// Wall milliseconds from one presented frame to the next.
    pub interval_ms: f64,
    pub coarse: bool,
    pub size: (u32, u32),
    pub slices: usize,
    pub rss_kib: u64,
}

/// The `--report` file.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    pub adapter: String,
    pub steps: Vec<StepResult>,
    pub frames: Vec<FrameRecord>,
    /// Whether every step passed.
    pub ok: bool,
}

/// Reads a script file.
pub fn load(path: &std::path::Path) -> anyhow::Result<Vec<Step>> {
    let text = lightprop_io::read_text(path, "a viewer script")
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    ron::Options::default()
        .from_str::<Vec<Step>>(&text)
        .map_err(|e| {
            anyhow::anyhow!(
                "{}:{}:{}: {}",
                path.display(),
                e.span.start.line,
                e.span.start.col,
                e.code
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_script_parses() {
        let doc = include_str!("script.rs");
        let start = doc.find("```ron").unwrap() + 6;
        let end = doc[start..].find("```").unwrap() + start;
        let text: String = doc[start..end]
            .lines()
            .map(|l| l.trim_start().trim_start_matches("//!"))
            .collect::<Vec<_>>()
            .join("\n");
        let steps: Vec<Step> = ron::from_str(&text).unwrap();
        assert_eq!(steps.len(), 7);
        assert!(matches!(steps[1], Step::Do(Action::Light { index: 0, .. })));
    }
}
