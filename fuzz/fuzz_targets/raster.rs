//! The image-texture decoders (Utah RLE, mtv, and what the image crate
//! reads) on arbitrary bytes: a value or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::image::read::decode;

fuzz_target!(|data: &[u8]| {
    if let Ok(r) = decode(data) {
        assert_eq!(r.data.len(), r.width * r.height * r.channels);
        let _ = r.get(r.width, r.height, r.channels);
    }
});
