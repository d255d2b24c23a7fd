//! Converters from other scene languages to Rayshade 4.0 text, which the
//! rest of the library then reads like any scene.

pub mod rs3;
