//! NFF text as words: runs of characters between whitespace, with `#`
//! starting a comment that runs to the end of the line (wherever it
//! stands, as the format says). Words carry their byte offset; lines and
//! columns are only worked out for messages.

/// One word and where it starts in the text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Word<'t> {
    pub text: &'t str,
    pub at: usize,
}

/// A comment's text (after the `#`, trimmed) and where its `#` is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Comment<'t> {
    pub text: &'t str,
    pub at: usize,
}

pub struct Words<'t> {
    src: &'t str,
    i: usize,
    /// Comments passed over since the last `take_comments`.
    comments: Vec<Comment<'t>>,
}

fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | b'\x0b' | b'\x0c')
}

impl<'t> Words<'t> {
    pub fn new(src: &'t str) -> Words<'t> {
        // Editors on some systems start UTF-8 files with a byte-order mark.
        let i = if src.starts_with('\u{feff}') { 3 } else { 0 };
        Words {
            src,
            i,
            comments: Vec::new(),
        }
    }

    /// The next word, over line ends and comments.
    pub fn next(&mut self) -> Option<Word<'t>> {
        let bytes = self.src.as_bytes();
        loop {
            match bytes.get(self.i) {
                None => return None,
                Some(b'#') => self.comment(),
                Some(&b) if is_space(b) => self.i += 1,
                Some(_) => return Some(self.word()),
            }
        }
    }

    /// The next word if it is on the current line, else `None` with the
    /// line's end (or its comment) left for `next`.
    pub fn next_on_line(&mut self) -> Option<Word<'t>> {
        let bytes = self.src.as_bytes();
        loop {
            match bytes.get(self.i) {
                None | Some(b'\n' | b'#') => return None,
                Some(&b) if is_space(b) => self.i += 1,
                Some(_) => return Some(self.word()),
            }
        }
    }

    /// The comments read over since the last call, in order.
    pub fn take_comments(&mut self) -> std::vec::Drain<'_, Comment<'t>> {
        self.comments.drain(..)
    }

    fn word(&mut self) -> Word<'t> {
        let bytes = self.src.as_bytes();
        let start = self.i;
        while let Some(&b) = bytes.get(self.i) {
            if is_space(b) || b == b'#' {
                break;
            }
            self.i += 1;
        }
        // Only ASCII bytes end a word, so both ends are character
        // boundaries.
        Word {
            text: &self.src[start..self.i],
            at: start,
        }
    }

    fn comment(&mut self) {
        let at = self.i;
        let end = self.src[at..].find('\n').map_or(self.src.len(), |n| at + n);
        self.comments.push(Comment {
            text: self.src[at + 1..end].trim(),
            at,
        });
        self.i = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(src: &str) -> Vec<(&str, usize)> {
        let mut w = Words::new(src);
        std::iter::from_fn(|| w.next().map(|w| (w.text, w.at))).collect()
    }

    #[test]
    fn words_split_on_whitespace_and_comments() {
        assert_eq!(
            all("s 1\t2\r\n  3 4# four\n#x\np"),
            [("s", 0), ("1", 2), ("2", 4), ("3", 9), ("4", 11), ("p", 22)]
        );
        assert_eq!(all(""), []);
        assert_eq!(all("# only\n"), []);
        assert_eq!(all("\u{feff}v"), [("v", 3)], "a byte-order mark is skipped");
        assert_eq!(all("é1 x"), [("é1", 0), ("x", 4)]);
    }

    #[test]
    fn comments_are_kept_with_their_places() {
        let mut w = Words::new("# head \nl 1 2 3 # light\n#\n");
        assert_eq!(w.next().map(|w| w.text), Some("l"));
        let c: Vec<_> = w.take_comments().collect();
        assert_eq!(
            c,
            [Comment {
                text: "head",
                at: 0
            }]
        );
        for _ in 0..3 {
            w.next();
        }
        assert_eq!(w.next(), None);
        let c: Vec<_> = w.take_comments().map(|c| (c.text, c.at)).collect();
        assert_eq!(c, [("light", 16), ("", 24)]);
    }

    #[test]
    fn next_on_line_stops_at_the_line_end_or_a_comment() {
        let mut w = Words::new("l 1 2 3 \n4");
        for _ in 0..4 {
            w.next();
        }
        assert_eq!(w.next_on_line(), None);
        assert_eq!(w.next().map(|w| w.text), Some("4"));
        let mut w = Words::new("l 1 # 5\n");
        w.next();
        assert_eq!(w.next_on_line().map(|w| w.text), Some("1"));
        assert_eq!(w.next_on_line(), None);
        assert_eq!(w.next(), None);
        assert_eq!(w.take_comments().count(), 1);
    }
}
