//! The scene language front end: preprocessor, lexer, parser, expressions
//! and diagnostics.

pub mod cpp;
pub mod diag;
pub mod keywords;
pub mod lexer;
pub mod parser;
mod rayshade3;
pub mod warnings;
