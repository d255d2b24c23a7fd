//! Transformations as written in the scene: a sequence of `translate`,
//! `scale`, `rotate` and `transform` steps, applied in the order written.
//! Steps whose arguments depend on `time` are re-evaluated per ray.

use crate::math::{Matrix, Transform, Vec3, deg2rad, vec3};
use crate::model::expr::{Expr, Instant};

#[derive(Clone, Debug, PartialEq)]
pub enum XformStep {
    Translate([Expr; 3]),
    Scale([Expr; 3]),
    /// Axis and angle in degrees, counter-clockwise.
    Rotate([Expr; 3], Expr),
    /// Three rows of the 3x3 matrix, then the translation.
    General(Box<[Expr; 12]>),
}

impl XformStep {
    fn is_animated(&self) -> bool {
        match self {
            XformStep::Translate(v) | XformStep::Scale(v) => v.iter().any(Expr::is_animated),
            XformStep::Rotate(v, a) => a.is_animated() || v.iter().any(Expr::is_animated),
            XformStep::General(m) => m.iter().any(Expr::is_animated),
        }
    }

    pub fn matrix(&self, now: Instant) -> Matrix {
        let v = |e: &[Expr; 3]| vec3(e[0].eval(now), e[1].eval(now), e[2].eval(now));
        match self {
            XformStep::Translate(e) => Matrix::translation(v(e)),
            XformStep::Scale(e) => Matrix::scale(v(e)),
            XformStep::Rotate(e, angle) => Matrix::rotation(v(e), deg2rad(angle.eval(now))),
            XformStep::General(m) => {
                let g = |i: usize| vec3(m[i].eval(now), m[i + 1].eval(now), m[i + 2].eval(now));
                Matrix::from_rows(g(0), g(3), g(6), g(9))
            }
        }
    }
}

/// A transformation: a fixed matrix when nothing in it is animated.
#[derive(Clone, Debug, PartialEq)]
pub struct Xform {
    steps: Vec<XformStep>,
    fixed: Option<Transform>,
}

/// Why a transformation cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub struct SingularTransform;

impl Xform {
    /// Builds a transformation; a constant one that cannot be inverted
    /// (a zero scale, say) is refused.
    pub fn new(steps: Vec<XformStep>) -> Result<Xform, SingularTransform> {
        let animated = steps.iter().any(XformStep::is_animated);
        let mut x = Xform { steps, fixed: None };
        if !animated {
            x.fixed = Some(x.compute(Instant::default()).ok_or(SingularTransform)?);
        }
        Ok(x)
    }

    pub fn from_transform(t: Transform) -> Xform {
        Xform {
            steps: Vec::new(),
            fixed: Some(t),
        }
    }

    pub fn is_animated(&self) -> bool {
        self.fixed.is_none()
    }

    /// This transformation followed by `later` (both applied in the order written).
    pub fn then(&self, later: &Xform) -> Result<Xform, SingularTransform> {
        match (self.fixed, later.fixed) {
            (Some(a), Some(b)) => Ok(Xform::from_transform(a.then(&b))),
            _ => {
                let mut steps = self.steps_or_matrix();
                steps.extend(later.steps_or_matrix());
                Xform::new(steps)
            }
        }
    }

    fn steps_or_matrix(&self) -> Vec<XformStep> {
        match self.fixed {
            Some(t) => {
                let m = t.fwd;
                let n = |v: f64| Expr::Num(v);
                vec![XformStep::General(Box::new([
                    n(m.m[0][0]),
                    n(m.m[0][1]),
                    n(m.m[0][2]),
                    n(m.m[1][0]),
                    n(m.m[1][1]),
                    n(m.m[1][2]),
                    n(m.m[2][0]),
                    n(m.m[2][1]),
                    n(m.m[2][2]),
                    n(m.t.x),
                    n(m.t.y),
                    n(m.t.z),
                ]))]
            }
            None => self.steps.clone(),
        }
    }

    fn compute(&self, now: Instant) -> Option<Transform> {
        let m = self
            .steps
            .iter()
            .fold(Matrix::IDENTITY, |acc, s| acc.then(&s.matrix(now)));
        Transform::new(m)
    }

    /// The transformation at an instant. An animated one that is singular at
    /// that instant falls back to the identity rather than producing NaNs.
    pub fn at(&self, now: Instant) -> Transform {
        match self.fixed {
            Some(t) => t,
            None => self.compute(now).unwrap_or(Transform::IDENTITY),
        }
    }

    /// Translation part of the transform at time zero (for reports).
    pub fn origin(&self) -> Vec3 {
        self.at(Instant::default()).fwd.t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn n3(a: f64, b: f64, c: f64) -> [Expr; 3] {
        [Expr::Num(a), Expr::Num(b), Expr::Num(c)]
    }

    #[test]
    fn steps_apply_in_written_order() {
        let x = Xform::new(vec![
            XformStep::Scale(n3(2.0, 2.0, 2.0)),
            XformStep::Translate(n3(1.0, 0.0, 0.0)),
        ])
        .unwrap();
        let p = x.at(Instant::default()).fwd.point(vec3(1.0, 0.0, 0.0));
        assert!((p - vec3(3.0, 0.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn animated_translation_follows_time() {
        let x = Xform::new(vec![XformStep::Translate([
            Expr::Time,
            Expr::Num(0.0),
            Expr::Num(0.0),
        ])])
        .unwrap();
        assert!(x.is_animated());
        let t = x.at(Instant {
            time: 2.5,
            frame: 0.0,
        });
        assert_eq!(t.fwd.t, vec3(2.5, 0.0, 0.0));
    }

    #[test]
    fn singular_constant_transform_is_refused() {
        assert!(Xform::new(vec![XformStep::Scale(n3(1.0, 0.0, 1.0))]).is_err());
    }
}
