//! The images a scene's textures have read, by file name: rayshade reads
//! each image once even when several textures use it.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use super::TextureError;
use crate::image::read::{Raster, read_raster};

/// Most memory all of a scene's image textures may take once decoded (four
/// bytes a sample: an 8192 x 8192 RGB image is 805 MB). A small file can
/// decode to a huge picture, so the bound is on what it decodes to.
pub const MAX_TEXTURE_BYTES: u64 = 2 << 30;

#[derive(Default)]
pub struct ImageCache {
    images: HashMap<String, Arc<Raster>>,
    /// Memory the decoded images take, in bytes.
    bytes: u64,
}

impl ImageCache {
    /// The image in `file`, read now unless an earlier texture read it.
    pub fn get(&mut self, file: &str) -> Result<Arc<Raster>, TextureError> {
        if let Some(r) = self.images.get(file) {
            return Ok(r.clone());
        }
        let r = Arc::new(read_raster(Path::new(file))?);
        let bytes = (r.data.len() * std::mem::size_of::<f32>()) as u64;
        if self.bytes + bytes > MAX_TEXTURE_BYTES {
            return Err(TextureError::ImageMemory {
                name: file.to_string(),
                width: r.width,
                height: r.height,
                total_mb: (self.bytes + bytes) >> 20,
                limit_mb: MAX_TEXTURE_BYTES >> 20,
            });
        }
        self.bytes += bytes;
        self.images.insert(file.to_string(), r.clone());
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_share_one_memory_bound() {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/scenes/features/tile.mtv"
        );
        // 8 x 8 RGB: 768 bytes decoded. Near the bound, it no longer fits.
        let mut cache = ImageCache::default();
        assert!(cache.get(file).is_ok());
        assert_eq!(cache.bytes, 768);
        let mut full = ImageCache {
            bytes: MAX_TEXTURE_BYTES - 100,
            ..Default::default()
        };
        let e = full.get(file).err().unwrap();
        assert!(matches!(e, TextureError::ImageMemory { .. }) && !e.is_io());
        let e = e.to_string();
        assert!(
            e.contains("tile.mtv (8x8)") && e.contains("at most 2048 MB"),
            "{e}"
        );
        // An image already read costs nothing more.
        assert!(cache.get(file).is_ok());
        assert_eq!(cache.bytes, 768);
    }
}
