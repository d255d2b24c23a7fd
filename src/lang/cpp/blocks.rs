//! Sixteen bytes of text classified at once, as bit masks: what a line
//! read without tokens (`engine::fast`) needs to know of each byte, and
//! where blanking comments (`source::clean`) must stop in code.
//!
//! On x86-64 the masks come from SSE2 (part of every such processor),
//! elsewhere from a loop over the bytes; a test holds the two to the same
//! answers.

/// Bytes classified at once.
pub(super) const BLOCK: usize = 16;

/// Bit k of each mask says it of byte k of a block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Masks {
    /// A letter or `_`: where a name may start.
    pub name: u32,
    /// A letter, a digit or `_`: what names and numbers run on over.
    pub word: u32,
    /// `"`, `'` or `$`: a literal, or a name the simple reading leaves to
    /// the tokens.
    pub odd: u32,
    /// A control byte or a byte of a non-ASCII character.
    pub rare: u32,
    /// A space.
    pub space: u32,
}

/// The masks of `block`.
pub(super) fn masks(block: &[u8; BLOCK]) -> Masks {
    #[cfg(target_arch = "x86_64")]
    {
        masks_sse2(block)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        masks_by_byte(block)
    }
}

/// `masks`, one byte at a time: the rule itself.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn masks_by_byte(block: &[u8; BLOCK]) -> Masks {
    let mut m = Masks::default();
    for (k, &c) in block.iter().enumerate() {
        let bit = 1 << k;
        let name = c.is_ascii_alphabetic() || c == b'_';
        if name {
            m.name |= bit;
        }
        if name || c.is_ascii_digit() {
            m.word |= bit;
        }
        if matches!(c, b'"' | b'\'' | b'$') {
            m.odd |= bit;
        }
        if !(0x20..0x80).contains(&c) {
            m.rare |= bit;
        }
        if c == b' ' {
            m.space |= bit;
        }
    }
    m
}

#[cfg(target_arch = "x86_64")]
fn masks_sse2(block: &[u8; BLOCK]) -> Masks {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of x86-64; the one load reads the sixteen
    // bytes of `block`.
    unsafe {
        let v = _mm_loadu_si128(block.as_ptr().cast());
        let splat = |c: u8| _mm_set1_epi8(c as i8);
        // `x` in `lo..lo + n` as an unsigned comparison made signed: the
        // range moved down to start at -128.
        let in_range = |x: __m128i, lo: u8, n: u8| {
            let moved = _mm_add_epi8(x, splat(0x80u8.wrapping_sub(lo)));
            _mm_cmplt_epi8(moved, splat(0x80u8.wrapping_add(n)))
        };
        // Setting bit 5 maps both cases of a letter, and no other byte,
        // onto `a..=z`.
        let letter = in_range(_mm_or_si128(v, splat(0x20)), b'a', 26);
        let name = _mm_or_si128(letter, _mm_cmpeq_epi8(v, splat(b'_')));
        let word = _mm_or_si128(name, in_range(v, b'0', 10));
        let odd = _mm_or_si128(
            _mm_or_si128(
                _mm_cmpeq_epi8(v, splat(b'"')),
                _mm_cmpeq_epi8(v, splat(b'\'')),
            ),
            _mm_cmpeq_epi8(v, splat(b'$')),
        );
        // Signed, bytes from 0x80 on are below 0x20 too.
        let rare = _mm_cmplt_epi8(v, splat(0x20));
        let space = _mm_cmpeq_epi8(v, splat(b' '));
        let bits = |x: __m128i| _mm_movemask_epi8(x) as u32;
        Masks {
            name: bits(name),
            word: bits(word),
            odd: bits(odd),
            rare: bits(rare),
            space: bits(space),
        }
    }
}

/// Bit k: byte k of `block` is one where blanking comments must look
/// closer in code: a line end (`\n`, `\r`), `/`, a quote or a backslash.
pub(super) fn code_stops(block: &[u8; BLOCK]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    {
        code_stops_sse2(block)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        code_stops_by_byte(block)
    }
}

/// `code_stops`, one byte at a time: the rule itself.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn code_stops_by_byte(block: &[u8; BLOCK]) -> u32 {
    block
        .iter()
        .enumerate()
        .filter(|(_, c)| matches!(c, b'\n' | b'\r' | b'/' | b'"' | b'\'' | b'\\'))
        .fold(0, |m, (k, _)| m | 1 << k)
}

#[cfg(target_arch = "x86_64")]
fn code_stops_sse2(block: &[u8; BLOCK]) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of x86-64; the one load reads the sixteen
    // bytes of `block`.
    unsafe {
        let v = _mm_loadu_si128(block.as_ptr().cast());
        let is = |c: u8| _mm_cmpeq_epi8(v, _mm_set1_epi8(c as i8));
        let ends = _mm_or_si128(is(b'\n'), is(b'\r'));
        let quotes = _mm_or_si128(is(b'"'), is(b'\''));
        let others = _mm_or_si128(is(b'/'), is(b'\\'));
        _mm_movemask_epi8(_mm_or_si128(_mm_or_si128(ends, quotes), others)) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every byte value at every place of a block, and random blocks: the
    /// same masks as byte by byte.
    #[test]
    fn masks_are_the_rule() {
        for c in 0..=255u8 {
            for k in 0..BLOCK {
                let mut block = [b'a'; BLOCK];
                block[k] = c;
                assert_eq!(masks(&block), masks_by_byte(&block), "{c} at {k}");
                assert_eq!(code_stops(&block), code_stops_by_byte(&block), "{c} at {k}");
            }
        }
        let mut x: u64 = 9;
        for _ in 0..20_000 {
            let mut block = [0u8; BLOCK];
            for b in &mut block {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *b = (x >> 56) as u8;
            }
            assert_eq!(masks(&block), masks_by_byte(&block), "{block:?}");
            assert_eq!(code_stops(&block), code_stops_by_byte(&block), "{block:?}");
        }
    }
}
