use std::path::PathBuf;

/// Everything that can be wrong with a scene. Messages name the file, the position or
/// field, and what would fix it.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The RON text does not parse into a scene.
    #[error("{file}:{line}:{col}: {message}")]
    Parse {
        file: String,
        line: usize,
        col: usize,
        message: String,
    },
    /// A field parsed but its value is not usable.
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
    /// A file the scene names could not be read.
    #[error("{file}: cannot read {path}: {source}")]
    Io {
        file: String,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A mesh or texture file exists but its content is unusable.
    #[error("{path}: {message}")]
    Asset { path: PathBuf, message: String },
}

impl SceneError {
    pub(crate) fn invalid(
        file: &str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError::Invalid {
            file: file.to_string(),
            field: field.into(),
            message: message.into(),
        }
    }
}
