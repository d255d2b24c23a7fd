//! Converters from other scene formats to rayshade 4.0 text. Each writes
//! text the parser reads, and keeps where each line came from, so that a
//! scene loaded through a converter reports its messages against the
//! original file's lines.

pub mod nff;
pub mod rs3;
