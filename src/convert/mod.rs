//! Converters from other formats to rayshade 4.0 scene text, one submodule
//! per format. Each reads its input whole, reports bad input as a located
//! [`Diagnostic`](crate::lang::diag::Diagnostic), and writes text that this
//! project's parser reads back.

pub mod obj;
