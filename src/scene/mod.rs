//! The parsed scene: everything the renderer needs, with no global state.

pub mod atmosphere;

use crate::light::Light;
use crate::math::{Color, Vec3, vec3};
use crate::object::{Aggregate, ChildList, MAX_MODEL_DEPTH, ObjKind, Object};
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
    /// No object of the World has a transformation, so a cached shadow
    /// occluder is tested exactly as the walk through the hierarchy tests it.
    pub untransformed: bool,
}

/// What a scene file gives besides its objects, as written.
#[derive(Clone, Debug)]
pub struct SceneParts {
    pub camera: CameraSpec,
    pub settings: FileSettings,
    /// In the order defined.
    pub lights: Vec<Light>,
    pub ambient: Color,
    pub background: Color,
    pub atmosphere: Atmosphere,
}

impl Default for SceneParts {
    fn default() -> SceneParts {
        SceneParts {
            camera: CameraSpec::default(),
            settings: FileSettings::default(),
            lights: Vec::new(),
            ambient: Color::WHITE,
            background: Color::BLACK,
            atmosphere: Atmosphere::default(),
        }
    }
}

/// Why the parts of a scene make no scene.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneError {
    /// No object at top level.
    Empty,
    /// The World would nest objects this deep.
    TooDeep(usize),
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            SceneError::Empty => write!(
                f,
                "nothing to be rendered: the scene has no object outside `name` definitions"
            ),
            SceneError::TooDeep(depth) => write!(
                f,
                "objects are nested {depth} deep; at most {MAX_MODEL_DEPTH} levels are supported"
            ),
        }
    }
}

impl std::error::Error for SceneError {}

impl Scene {
    /// Makes the scene as rayshade's WorldSetup does: the World, a list of
    /// the top-level `objects` with its hierarchy; the lights in the order
    /// rayshade shades with them (it links each new light in front of the
    /// others), or its default light when there is none; and whether any
    /// surface is transparent.
    ///
    /// A scene without objects is refused, as rayshade refuses it: a
    /// picture of the background alone is almost always a scene that went
    /// wrong, or no scene at all (an empty file, Ctrl-D on standard input).
    pub fn assemble(parts: SceneParts, objects: Vec<Object>) -> Result<Scene, SceneError> {
        if objects.is_empty() {
            return Err(SceneError::Empty);
        }
        Scene::assemble_world(parts, Aggregate::new(objects))
    }

    /// `assemble` for top-level objects gathered in a `ChildList` as they
    /// were read (which packs a large list's plain primitives as they
    /// come, instead of holding them all as objects first).
    pub fn assemble_list(parts: SceneParts, objects: ChildList) -> Result<Scene, SceneError> {
        if objects.is_empty() {
            return Err(SceneError::Empty);
        }
        Scene::assemble_world(parts, objects.into_aggregate())
    }

    fn assemble_world(parts: SceneParts, world: Aggregate) -> Result<Scene, SceneError> {
        let mut world = Object::new(ObjKind::Aggregate(world));
        world.name = Some("World".into());
        let depth = world.depth();
        if depth > MAX_MODEL_DEPTH {
            return Err(SceneError::TooDeep(depth));
        }
        let mut lights = parts.lights;
        lights.reverse();
        if lights.is_empty() {
            lights.push(
                Light::directional(Color::WHITE, vec3(1.0, -1.0, 1.0)).expect("valid direction"),
            );
        }
        Ok(Scene {
            camera: parts.camera,
            settings: parts.settings,
            lights,
            ambient: parts.ambient,
            background: parts.background,
            atmosphere: parts.atmosphere,
            all_opaque: !crate::object::any_transparent(&world),
            untransformed: !crate::object::any_transformed(&world),
            world,
        })
    }

    /// The objects instantiated at top level.
    pub fn world_children(&self) -> &[Object] {
        match &self.world.kind {
            crate::object::ObjKind::Aggregate(a) => &a.children,
            _ => &[],
        }
    }
}
