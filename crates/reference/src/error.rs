use std::path::PathBuf;

/// Everything the reference renderer can fail on. Messages name the file, field or setting
/// and what would fix it.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The scene file could not be read, parsed or validated, or a volume failed to load.
    #[error(transparent)]
    Scene(#[from] lightprop_scene::SceneError),
    /// A render setting is out of range.
    #[error("render setting `{field}`: {message}")]
    InvalidSettings {
        field: &'static str,
        message: String,
    },
    /// The output file exists and overwriting was not asked for.
    #[error("{path} already exists; pass --force to overwrite it")]
    OutputExists { path: PathBuf },
    /// The output file's extension names no format the renderer writes.
    #[error("{path}: unsupported output format; use .exr (linear HDR) or .png (tonemapped sRGB)")]
    UnsupportedOutput { path: PathBuf },
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An image could not be read or written.
    #[error(transparent)]
    Image(#[from] lightprop_metrics::MetricsError),
    /// A cache metadata file exists but does not parse.
    #[error("{path}: corrupt cache entry: {message}")]
    CacheEntry { path: PathBuf, message: String },
}

impl ReferenceError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ReferenceError::Io {
            path: path.into(),
            source,
        }
    }
}
