//! The scene language front end.

pub mod cpp;
pub mod diag;
pub mod expr;
