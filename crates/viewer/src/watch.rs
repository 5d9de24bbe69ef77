//! Live reload: the scene and pipeline files watched through `notify` (inotify on Linux). The
//! folders are watched, not the files, because editors save by writing a new file and renaming
//! it over the old one, which ends a watch on the file itself.

use anyhow::{Context, Result};
use notify::{RecursiveMode, Watcher as _};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};

pub struct Watcher {
    _watcher: notify::RecommendedWatcher,
    events: Receiver<notify::Result<notify::Event>>,
    scene: Option<PathBuf>,
    pipeline: Option<PathBuf>,
    /// Set when a change was reloaded (or its error shown), for a script waiting on it.
    reloaded: Cell<bool>,
}

/// The path as the watcher reports it: absolute, its folder's links resolved.
fn absolute(p: &Path) -> PathBuf {
    let p = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    match (p.parent(), p.file_name()) {
        (Some(dir), Some(name)) => dir
            .canonicalize()
            .map(|d| d.join(name))
            .unwrap_or(p.clone()),
        _ => p,
    }
}

impl Watcher {
    /// Watches the folders of `scene` and `pipeline` (either may be absent).
    pub fn new(scene: Option<&Path>, pipeline: Option<&Path>) -> Result<Watcher> {
        let (tx, events) = channel();
        let mut watcher = notify::recommended_watcher(tx).context("starting the file watcher")?;
        let scene = scene.map(absolute);
        let pipeline = pipeline.map(absolute);
        let mut dirs: Vec<PathBuf> = scene
            .iter()
            .chain(pipeline.iter())
            .filter_map(|p| p.parent().map(Path::to_path_buf))
            .collect();
        dirs.dedup();
        for d in &dirs {
            watcher
                .watch(d, RecursiveMode::NonRecursive)
                .with_context(|| format!("watching {}", d.display()))?;
        }
        Ok(Watcher {
            _watcher: watcher,
            events,
            scene,
            pipeline,
            reloaded: Cell::new(false),
        })
    }

    /// Whether the scene file and the pipeline file changed since the last call.
    pub fn changed(&self) -> (bool, bool) {
        let (mut scene, mut pipeline) = (false, false);
        while let Ok(event) = self.events.try_recv() {
            let Ok(event) = event else { continue };
            if matches!(event.kind, notify::EventKind::Access(_)) {
                continue;
            }
            for p in &event.paths {
                let p = absolute(p);
                scene |= self.scene.as_ref() == Some(&p);
                pipeline |= self.pipeline.as_ref() == Some(&p);
            }
        }
        (scene, pipeline)
    }

    pub fn mark_reloaded(&self) {
        self.reloaded.set(true);
    }

    /// Whether a reload ran since the last call.
    pub fn take_reloaded(&self) -> bool {
        self.reloaded.replace(false)
    }
}
