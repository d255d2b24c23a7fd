//! Converters from other scene and mesh formats to rayshade 4.0 text, one
//! submodule per format. Each writes text the parser reads. The scene
//! converters (`nff`, `rs3`) keep where each line came from, so that a
//! scene loaded through one reports its messages against the original
//! file's lines; the mesh converter (`obj`) checks the whole mesh before
//! it writes anything, reporting bad input against the OBJ and MTL files.

pub mod nff;
pub mod obj;
pub mod rs3;
