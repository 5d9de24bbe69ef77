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
    /// An OBJ file is missing or malformed: names the file, the offending line when there
    /// is one, and what was expected.
    #[error("{}: {message}", location(path, *line))]
    ObjFile {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    /// A PLY or glTF file is missing or malformed: names the file, the line when there is
    /// one (ASCII PLY), and in the message the element, accessor or field and what was
    /// expected.
    #[error("{}: {message}", location(path, *line))]
    MeshFile {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    /// A mesh of the scene could not be built: names the scene file and the mesh's field,
    /// then says what is wrong (`error` is part of the message, not a separate cause).
    #[error("{file}: field `{field}`: {error}")]
    Mesh {
        file: String,
        field: String,
        error: Box<SceneError>,
    },
    /// A volume file's header or data is unusable: names the file, the header field (with
    /// its line in `file` when known) and what was expected.
    #[error("{}: field `{field}`: {message}", location(file, *line))]
    VolumeFile {
        file: PathBuf,
        line: Option<usize>,
        field: String,
        message: String,
    },
}

fn location(file: &std::path::Path, line: Option<usize>) -> String {
    match line {
        Some(l) => format!("{}:{l}", file.display()),
        None => file.display().to_string(),
    }
}

impl SceneError {
    pub fn invalid(file: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        SceneError::Invalid {
            file: file.to_string(),
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn volume_file(
        file: &std::path::Path,
        line: Option<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError::VolumeFile {
            file: file.to_path_buf(),
            line,
            field: field.into(),
            message: message.into(),
        }
    }
}
