use std::path::PathBuf;

/// What can go wrong while exporting. Messages name the path or the scene field.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The scene, one of its meshes, volumes or textures could not be loaded.
    #[error(transparent)]
    Scene(#[from] lightprop_scene::SceneError),
    /// The output folder already holds files and `force` was not given.
    #[error(
        "{}: the folder is not empty; pass --force to write into it (the files of an earlier \
         export there are replaced)",
        path.display()
    )]
    NotEmpty { path: PathBuf },
    /// The output path exists and is not a folder.
    #[error("{}: exists and is not a folder", path.display())]
    NotAFolder { path: PathBuf },
    /// An output file could not be written (atomically: nothing partial is left).
    #[error(transparent)]
    Output(#[from] lightprop_io::WriteError),
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An option or a scene value the target format cannot take.
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    /// A `.vol` file is malformed.
    #[error("{}: {message}", path.display())]
    Vol { path: PathBuf, message: String },
}

impl ExportError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> ExportError {
        let path = path.into();
        move |source| ExportError::Io { path, source }
    }
}
