//! The C preprocessor pass (being filled in).
