//! The scene language front end.

pub mod cpp;
pub mod expr;
