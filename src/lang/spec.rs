//! What the parser read for a primitive, texture or mapping, before it is
//! turned into geometry or a texture by `lang::build`. Keeping the raw
//! arguments apart from construction keeps the grammar in one place and the
//! constructors free of parser types.

use crate::math::{Vec2, Vec3};
use crate::model::surface::Surface;
use crate::texture::Component;

#[derive(Clone, Debug, PartialEq)]
pub enum PrimSpec {
    Sphere {
        radius: f64,
        center: Vec3,
    },
    Box {
        a: Vec3,
        b: Vec3,
    },
    Plane {
        point: Vec3,
        normal: Vec3,
    },
    Disc {
        radius: f64,
        center: Vec3,
        normal: Vec3,
    },
    Cylinder {
        radius: f64,
        base: Vec3,
        apex: Vec3,
    },
    Cone {
        base_radius: f64,
        base: Vec3,
        apex_radius: f64,
        apex: Vec3,
    },
    Torus {
        major: f64,
        minor: f64,
        center: Vec3,
        normal: Vec3,
    },
    /// Threshold and (strength, radius, centre) of each metaball.
    Blob {
        threshold: f64,
        balls: Vec<(f64, f64, Vec3)>,
    },
    Triangle {
        p: [Vec3; 3],
    },
    PhongTriangle {
        p: [Vec3; 3],
        n: [Vec3; 3],
    },
    TriangleUv {
        p: [Vec3; 3],
        n: [Vec3; 3],
        uv: [Vec2; 3],
    },
    Polygon {
        points: Vec<Vec3>,
    },
    HeightField {
        file: String,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum MappingSpec {
    Uv,
    /// Optional (origin, up/normal axis, u axis).
    Spherical(Option<(Vec3, Vec3, Vec3)>),
    Cylindrical(Option<(Vec3, Vec3, Vec3)>),
    Planar(Option<(Vec3, Vec3, Vec3)>),
}

#[derive(Clone, Debug, PartialEq, Default)]
pub struct ImageTextureSpec {
    pub file: String,
    pub components: Vec<Component>,
    pub tile: Option<(f64, f64)>,
    pub textsurf: Option<Surface>,
    /// (hi, lo) as written after `range`.
    pub range: Option<(f64, f64)>,
    pub smooth: bool,
    pub mapping: Option<MappingSpec>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TextureSpec {
    Checker(Surface),
    Blotch {
        mix: f64,
        surf: Surface,
    },
    Bump {
        scale: f64,
    },
    Marble {
        colormap: Option<String>,
    },
    Fbm {
        offset: f64,
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
        thresh: f64,
        colormap: Option<String>,
    },
    FbmBump {
        offset: f64,
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
    },
    Wood,
    Gloss {
        glossiness: f64,
    },
    Cloud {
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
        cthresh: f64,
        lthresh: f64,
        tscale: f64,
    },
    Sky {
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
        cthresh: f64,
        othresh: f64,
    },
    Stripe {
        surf: Surface,
        width: f64,
        bump: f64,
        mapping: MappingSpec,
    },
    Windy {
        scale: f64,
        wscale: f64,
        cscale: f64,
        bscale: f64,
        octaves: i32,
        tscale: f64,
        hscale: f64,
        offset: f64,
    },
    Mount {
        colormap: String,
        turb: f64,
        slope: f64,
    },
    Image(Box<ImageTextureSpec>),
}

impl TextureSpec {
    /// The data file the texture reads, if any (a colormap or an image).
    pub fn data_file(&self) -> Option<&str> {
        match self {
            TextureSpec::Marble { colormap } | TextureSpec::Fbm { colormap, .. } => {
                colormap.as_deref()
            }
            TextureSpec::Mount { colormap, .. } => Some(colormap),
            TextureSpec::Image(spec) => Some(&spec.file),
            _ => None,
        }
    }
}

impl PrimSpec {
    /// The data file the primitive reads, if any (a height field).
    pub fn data_file(&self) -> Option<&str> {
        match self {
            PrimSpec::HeightField { file } => Some(file),
            _ => None,
        }
    }
}
