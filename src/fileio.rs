//! Reading input files with a size limit, so that a device or an endless
//! pipe named as a data file (`/dev/zero` as a colormap) is an error
//! instead of exhausting memory.

use std::io::{self, Read};
use std::path::Path;

use thiserror::Error;

/// What is read at most from something that is not a regular file (a
/// device, a pipe), whose size cannot be known beforehand.
const STREAM_LIMIT: u64 = 64 << 20;

/// Why [`read_bounded`] gave up: the file could not be read, or it is
/// larger than the limit. (The path is for the caller to add.)
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReadError {
    /// Opening or reading failed.
    #[error(transparent)]
    Io(#[from] io::Error),
    /// A regular file larger than the limit, refused before reading.
    #[error("the file is larger than {limit} bytes")]
    TooLarge { limit: u64 },
    /// More than the limit could be read: a device or a pipe, whose size is
    /// not known beforehand (or a file that grew while it was read).
    #[error("the file is larger than {limit} bytes (is it a device or a pipe?)")]
    StreamTooLarge { limit: u64 },
}

impl ReadError {
    /// Whether a size limit, not an I/O failure, refused the file.
    pub fn is_limit(&self) -> bool {
        matches!(
            self,
            ReadError::TooLarge { .. } | ReadError::StreamTooLarge { .. }
        )
    }
}

/// Reads all of `path`, refusing more than `limit` bytes (and more than
/// STREAM_LIMIT from anything but a regular file).
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    let limit = if meta.is_file() {
        limit
    } else {
        limit.min(STREAM_LIMIT)
    };
    if meta.is_file() && meta.len() > limit {
        return Err(ReadError::TooLarge { limit });
    }
    let mut bytes = crate::room::bytes_with_room(if meta.is_file() {
        meta.len() as usize
    } else {
        0
    });
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::StreamTooLarge { limit });
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endless_input_is_refused() {
        let e = read_bounded(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(
            matches!(e, ReadError::StreamTooLarge { limit: 1000 }),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "the file is larger than 1000 bytes (is it a device or a pipe?)"
        );
        let dir = std::env::temp_dir().join(format!("rayshade-fileio-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a");
        std::fs::write(&f, b"12345").unwrap();
        assert_eq!(read_bounded(&f, 5).unwrap(), b"12345");
        let e = read_bounded(&f, 4).unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { limit: 4 }) && e.is_limit());
        assert_eq!(e.to_string(), "the file is larger than 4 bytes");
        let e = read_bounded(&dir.join("missing"), 4).unwrap_err();
        match &e {
            ReadError::Io(io) => assert_eq!(io.kind(), io::ErrorKind::NotFound),
            other => panic!("{other:?}"),
        }
        assert!(!e.is_limit());
        std::fs::remove_dir_all(&dir).ok();
    }
}
