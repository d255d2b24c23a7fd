//! The parsed scene: everything the renderer needs, with no global state.

pub mod atmosphere;

use crate::light::Light;
use crate::math::{Color, Vec3, vec3};
use crate::object::Object;
use atmosphere::Atmosphere;

/// Camera as the scene file describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    pub eyep: Vec3,
    pub lookp: Vec3,
    pub up: Vec3,
    pub hfov: f64,
    /// Derived from the resolution when not given.
    pub vfov: Option<f64>,
    pub aperture: f64,
    /// Defaults to the distance from eye to look point.
    pub focaldist: Option<f64>,
}

impl Default for CameraSpec {
    /// Rayshade's defaults (defaults.h).
    fn default() -> CameraSpec {
        CameraSpec {
            eyep: vec3(0.0, -10.0, 0.0),
            lookp: Vec3::ZERO,
            up: vec3(0.0, 0.0, 1.0),
            hfov: 45.0,
            vfov: None,
            aperture: 0.0,
            focaldist: None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    Box,
    Gauss,
}

/// Report settings of the `report` keyword.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReportSpec {
    pub verbose: bool,
    pub quiet: bool,
    pub freq: Option<i32>,
    pub file: Option<String>,
}

/// Render settings written in the scene file. `None` means "not given";
/// the command line takes precedence over these, the defaults come last.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FileSettings {
    pub resolution: Option<(i32, i32)>,
    pub window: Option<[i32; 4]>,
    pub crop: Option<[f64; 4]>,
    pub samples: Option<i32>,
    pub jitter: Option<bool>,
    pub filter: Option<(FilterKind, Option<f64>)>,
    pub contrast: Option<Color>,
    pub cutoff: Option<Color>,
    pub maxdepth: Option<i32>,
    pub eyesep: Option<f64>,
    pub frames: Option<i32>,
    pub starttime: Option<f64>,
    pub framelength: Option<f64>,
    pub shutter: Option<f64>,
    /// Each `shadowtransp` toggles, as in rayshade.
    pub shadowtransp_toggles: u32,
    pub outfile: Option<String>,
    pub report: ReportSpec,
}

#[derive(Debug)]
pub struct Scene {
    pub camera: CameraSpec,
    pub settings: FileSettings,
    /// In rayshade's order: the last defined first.
    pub lights: Vec<Light>,
    /// Ambient light (`light I ambient`), white by default.
    pub ambient: Color,
    pub background: Color,
    pub atmosphere: Atmosphere,
    /// The World object: a list of everything instantiated at top level.
    pub world: Object,
    /// No object's surface is transparent, so shadow rays can stop at the
    /// first hit.
    pub all_opaque: bool,
}

impl Scene {
    /// The objects instantiated at top level.
    pub fn world_children(&self) -> &[Object] {
        match &self.world.kind {
            crate::object::ObjKind::Aggregate(a) => &a.children,
            _ => &[],
        }
    }
}
