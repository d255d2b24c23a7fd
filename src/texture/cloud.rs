//! `cloud`: Gardner-style cloud on a unit sphere (in primitive space):
//! transparency from fBm, thinning toward the silhouette.

use super::{ShadePoint, TextSpace, noise};
use super::{Syntax, Texture};
use crate::math::{EPSILON, Vec3};
use crate::model::syntax::Param;

#[derive(Clone, Debug, PartialEq)]
pub struct Cloud {
    scale: f64,
    omega: f64,
    lambda: f64,
    octaves: i32,
    cthresh: f64,
    range: f64,
    transcale: f64,
    maxval: f64,
}

/// `cloud SCALE H LAMBDA OCTAVES CTHRESH LTHRESH TSCALE`.
pub const SYNTAX: Syntax = Syntax {
    keyword: "cloud",
    params: &[
        Param::Number("the scale"),
        Param::Number("h"),
        Param::Number("lambda"),
        Param::Octaves,
        Param::Number("the cloud threshold"),
        Param::Number("the lower threshold"),
        Param::Number("the transparency scale"),
    ],
    build: |a, _| {
        let t = Cloud::new(
            a.number(),
            a.number(),
            a.number(),
            a.whole(),
            a.number(),
            a.number(),
            a.number(),
        );
        Ok(Texture::Cloud(t))
    },
};

impl Cloud {
    pub fn new(
        scale: f64,
        h: f64,
        lambda: f64,
        octaves: i32,
        cthresh: f64,
        lthresh: f64,
        transcale: f64,
    ) -> Cloud {
        let beta = 1.0 + 2.0 * h;
        Cloud {
            scale,
            omega: lambda.powf(-0.5 * beta),
            lambda,
            octaves,
            cthresh,
            range: lthresh - cthresh,
            transcale,
            // Rayshade normalizes by 1 / (1 - beta) here (sky uses omega).
            maxval: 1.0 / (1.0 - beta),
        }
    }

    pub(super) fn apply(&self, pt: &mut ShadePoint, pos: Vec3, space: &TextSpace) {
        let m = &space.prim2text.inv;
        let rpos = m.point(pt.ray.pos);
        let mut rdir = m.vector(pt.ray.dir);
        rdir.normalize();

        let s = &mut pt.surf;
        let dsquared = rpos.dot(rpos);
        if dsquared.abs() < 1.0 + EPSILON {
            // Seen from inside the sphere: invisible.
            s.transp = 1.0;
            s.amb = crate::math::Color::BLACK;
            s.diff = crate::math::Color::BLACK;
            return;
        }
        let it = noise::fbm(pos, self.omega, self.lambda, self.octaves);
        let it = ((self.maxval + it) * 0.5 / self.maxval).clamp(0.0, 1.0);
        let d = dsquared.sqrt();
        let beta = (dsquared - 1.0).sqrt() / d;
        let alpha = -rpos.dot(rdir) / d;
        // 0 on the silhouette, 1 at the centre.
        let limb = (alpha - beta) / (1.0 - beta);
        let transp = 1.0 - (it - self.cthresh - self.range * (1.0 - limb)) / self.transcale;
        s.transp = transp.clamp(0.0, 1.0);
        s.diff = s
            .diff
            .scale((1.0 - s.transp) * (1.0 - self.scale + self.scale * it));
        s.amb = s.amb.scale(1.0 - s.transp);
    }
}
