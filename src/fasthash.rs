//! A quick hash for the in-memory tables of the load: keys made of whole
//! words (the bit patterns of a scene's numbers, addresses), looked up
//! once per vertex or surface of scenes with millions of them. The keys
//! are not chosen against the table, and the standard hasher would cost
//! more than the rest of the work it serves.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Each 8-byte word rotated into the state and mixed by one multiply.
#[derive(Default)]
pub struct WordHasher(u64);

impl Hasher for WordHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(w));
        }
    }
    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

/// A map hashed by `WordHasher`.
pub type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<WordHasher>>;

#[cfg(test)]
mod tests {
    use super::*;

    /// A word hashes alike whether written whole or as its bytes, and a
    /// short tail counts as a word padded with zeros.
    #[test]
    fn words_and_their_bytes_hash_alike() {
        let x = 0x0123_4567_89ab_cdefu64;
        let mut a = WordHasher::default();
        a.write_u64(x);
        let mut b = WordHasher::default();
        b.write(&x.to_le_bytes());
        assert_eq!(a.finish(), b.finish());
        let mut c = WordHasher::default();
        c.write(&[1, 2, 3]);
        let mut d = WordHasher::default();
        d.write_u64(u64::from_le_bytes([1, 2, 3, 0, 0, 0, 0, 0]));
        assert_eq!(c.finish(), d.finish());
        assert_ne!(a.finish(), c.finish());
    }
}
