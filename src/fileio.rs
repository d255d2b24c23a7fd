//! Reading input files with a size limit, so that a device or an endless
//! pipe named as a data file (`/dev/zero` as a colormap) is an error
//! instead of exhausting memory.

use std::io::Read;
use std::path::Path;

/// What is read at most from something that is not a regular file (a
/// device, a pipe), whose size cannot be known beforehand.
const STREAM_LIMIT: u64 = 64 << 20;

/// Reads all of `path`, refusing more than `limit` bytes (and more than
/// STREAM_LIMIT from anything but a regular file).
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    let limit = if meta.is_file() {
        limit
    } else {
        limit.min(STREAM_LIMIT)
    };
    if meta.is_file() && meta.len() > limit {
        return Err(std::io::Error::other(format!(
            "the file is larger than {limit} bytes"
        )));
    }
    let mut bytes = Vec::with_capacity(if meta.is_file() {
        meta.len() as usize
    } else {
        0
    });
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "the file is larger than {limit} bytes (is it a device or a pipe?)"
        )));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endless_input_is_refused() {
        let e = read_bounded(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(e.to_string().contains("larger than 1000 bytes"));
        let dir = std::env::temp_dir().join(format!("rayshade-fileio-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a");
        std::fs::write(&f, b"12345").unwrap();
        assert_eq!(read_bounded(&f, 5).unwrap(), b"12345");
        assert!(read_bounded(&f, 4).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
