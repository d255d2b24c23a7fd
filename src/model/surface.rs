//! Surface descriptions: the optical properties shading reads.

use crate::math::Color;

/// Default specular exponent (rayshade's DEFAULT_PHONGPOW).
pub const DEFAULT_SPECPOW: f64 = 15.0;
/// Default index of refraction.
pub const DEFAULT_INDEX: f64 = 1.0;

#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub amb: Color,
    pub diff: Color,
    pub spec: Color,
    /// Colour of light diffusely transmitted (translucency).
    pub translu: Color,
    /// Colour of light specularly transmitted.
    pub body: Color,
    /// Specular reflection exponent.
    pub srexp: f64,
    /// Specular transmission exponent (translucent highlights).
    pub stexp: f64,
    /// Attenuation per unit distance inside (`extinct`).
    pub statten: f64,
    pub index: f64,
    pub reflect: f64,
    pub transp: f64,
    pub translucency: f64,
    pub noshadow: bool,
}

impl Default for Surface {
    /// A new surface as rayshade's `SurfaceCreate` makes it: black, opaque,
    /// with a white body colour.
    fn default() -> Surface {
        Surface {
            amb: Color::BLACK,
            diff: Color::BLACK,
            spec: Color::BLACK,
            translu: Color::BLACK,
            body: Color::WHITE,
            srexp: DEFAULT_SPECPOW,
            stexp: DEFAULT_SPECPOW,
            statten: 1.0,
            index: DEFAULT_INDEX,
            reflect: 0.0,
            transp: 0.0,
            translucency: 0.0,
            noshadow: false,
        }
    }
}

impl Surface {
    /// The surface used where none is bound (rayshade's `DefaultSurface`).
    pub fn fallback() -> Surface {
        Surface {
            amb: Color::gray(0.1),
            diff: Color::gray(0.6),
            spec: Color::gray(0.5),
            srexp: 12.0,
            stexp: 12.0,
            ..Surface::default()
        }
    }
}
