//! The tile-file reader (`job::tile::decode`, what `rayshade-merge` reads)
//! on arbitrary bytes: a tile or an error, never a panic. Inputs whose
//! checksum is wrong are tried again with it made right, so that the
//! fuzzer gets past it to the pixels; a tile read back is written again
//! and reads back the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::job::tile::{checksum, decode, write_tile};

fuzz_target!(|data: &[u8]| {
    let mut sealed;
    let mut input = data;
    if decode("fuzz.rstile", data).is_err() && data.len() >= 8 {
        sealed = data[..data.len() - 8].to_vec();
        let sum = checksum(&sealed);
        sealed.extend_from_slice(&sum.to_le_bytes());
        input = &sealed;
    }
    match decode("fuzz.rstile", input) {
        Ok(tile) => {
            let mut again = Vec::new();
            write_tile(&mut again, &tile.info, &tile.pixels, &tile.states)
                .expect("writing to memory");
            let back = decode("again.rstile", &again).expect("a tile written reads back");
            assert_eq!(back.info, tile.info);
            assert_eq!(back.states, tile.states);
        }
        Err(e) => drop(e.to_string()),
    }
});
