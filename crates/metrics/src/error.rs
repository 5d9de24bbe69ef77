use std::path::PathBuf;

/// What can go wrong when reading, writing or comparing images.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// Two images that must have the same size do not.
    #[error(
        "image sizes differ: test is {test_width}x{test_height}, reference is {reference_width}x{reference_height}; render both at the same resolution"
    )]
    SizeMismatch {
        test_width: u32,
        test_height: u32,
        reference_width: u32,
        reference_height: u32,
    },
    /// A pixel buffer does not hold width * height pixels.
    #[error("a {width}x{height} image needs {expected} floats but the buffer holds {actual}")]
    BufferLength {
        width: u32,
        height: u32,
        expected: usize,
        actual: usize,
    },
    /// An image file could not be opened or decoded.
    #[error("cannot read image {path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    /// An output could not be written atomically (the message names the file and the cause).
    #[error(transparent)]
    Output(#[from] lightprop_io::WriteError),
    /// An image could not be encoded.
    #[error("cannot encode the image as {format}: {source}")]
    Encode {
        format: &'static str,
        #[source]
        source: image::ImageError,
    },
}

/// Fails with [`MetricsError::SizeMismatch`] unless both sizes agree.
pub(crate) fn check_sizes(test: (u32, u32), reference: (u32, u32)) -> Result<(), MetricsError> {
    if test == reference {
        Ok(())
    } else {
        Err(MetricsError::SizeMismatch {
            test_width: test.0,
            test_height: test.1,
            reference_width: reference.0,
            reference_height: reference.1,
        })
    }
}
