//! Image output and input (being filled in).
