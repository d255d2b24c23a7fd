//! `stripe`: a raised (or sunken) stripe along the low u and v edges of
//! each unit square of texture coordinates.

use super::{
    ShadePoint, TextSpace, make_bump,
    mapping::{Mapping, text_to_uv},
};
use super::{Syntax, Texture};
use crate::math::Vec3;
use crate::model::surface::Surface;
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Stripe {
    surf: Surface,
    width: f64,
    bump: f64,
    mapping: Mapping,
}

/// What the stripe does at a point of the unit square.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Region {
    Flat,
    /// The floor of the stripe, which takes the stripe's surface.
    Stripe,
    /// The sloped edges: bump slopes along u and v.
    Slope(f64, f64),
}

/// `stripe SURFACE WIDTH BUMP [map ...]`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "stripe",
    params: &[
        Param::Surface("the stripe surface"),
        Param::Number("the width"),
        Param::Number("the bump"),
        Param::Options(&[("map", &[Param::Mapping])]),
    ],
    build: |a, _| {
        let (surf, width, bump) = (a.surface(), a.number(), a.number());
        let mut mapping = Mapping::uv();
        while a.option().is_some() {
            mapping = Mapping::from_spec(a.mapping())?;
        }
        Ok(Texture::Stripe(Stripe::new(surf, width, bump, mapping)))
    },
};

impl Stripe {
    pub fn new(surf: Surface, width: f64, bump: f64, mapping: Mapping) -> Stripe {
        Stripe {
            surf,
            width,
            bump,
            mapping,
        }
    }

    fn region(&self, u: f64, v: f64) -> Region {
        let w = self.width;
        let u = u - u.floor();
        let v = v - v.floor();
        if u > 2.0 * w && v > 2.0 * w && u <= 1.0 - w && v <= 1.0 - w {
            return Region::Flat;
        }
        if u < w || v < w {
            return Region::Stripe;
        }
        // Drop the floor from the square, then pick the nearest edge by
        // the diagonals.
        let u = (u - w) / (1.0 - w);
        let v = (v - w) / (1.0 - w);
        let b = self.bump;
        if v < u {
            if v < 1.0 - u {
                Region::Slope(0.0, -b)
            } else {
                Region::Slope(b, 0.0)
            }
        } else if v < 1.0 - u {
            Region::Slope(-b, 0.0)
        } else {
            Region::Slope(0.0, b)
        }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3, space: &TextSpace) {
        let (uv, (dpdu, dpdv)) = text_to_uv(&self.mapping, pt.prim, pos, pt.gnorm, space, true);
        match self.region(uv.u, uv.v) {
            Region::Flat => {}
            Region::Stripe => pt.surf = self.surf.clone(),
            Region::Slope(fu, fv) => make_bump(&mut pt.norm, dpdu, dpdv, fu, fv),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_follow_rayshades_diagram() {
        let s = Stripe::new(Surface::default(), 0.1, 3.0, Mapping::uv());
        // Interior (u, v in (0.2, 0.9]) is flat; integer parts are dropped.
        assert_eq!(s.region(0.5, 0.5), Region::Flat);
        assert_eq!(s.region(7.5, -3.5), Region::Flat);
        assert_eq!(s.region(0.9, 0.9), Region::Flat);
        // Below the width on either axis: the stripe itself.
        assert_eq!(s.region(0.05, 0.5), Region::Stripe);
        assert_eq!(s.region(0.5, 0.05), Region::Stripe);
        assert_eq!(s.region(-0.97, 0.5), Region::Stripe);
        // Edges: with w = .1, u' = (u - .1) / .9.
        // u = .15 -> u' = .0556, v = .5 -> v' = .444: v >= u, v < 1 - u: left.
        assert_eq!(s.region(0.15, 0.5), Region::Slope(-3.0, 0.0));
        // u = .95 -> u' = .944 > v' = .444, v' >= 1 - u': right.
        assert_eq!(s.region(0.95, 0.5), Region::Slope(3.0, 0.0));
        // v = .15: bottom; v = .95: top.
        assert_eq!(s.region(0.5, 0.15), Region::Slope(0.0, -3.0));
        assert_eq!(s.region(0.5, 0.95), Region::Slope(0.0, 3.0));
    }
}
