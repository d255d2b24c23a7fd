//! Constructive solid geometry on two operands, as rayshade's csg.c
//! classifies hits: each operand's nearest hit is found, and the ray walks
//! forward through the operands' surfaces until it reaches a point on the
//! boundary of the combined solid. The enter/exit flag that CSG decides is
//! stored in the hit list, since the primitive alone cannot know it.
//!
//! The scene language allows more than two operands: a union or an
//! intersection of all of them, a difference of the first and all the
//! others (see `Csg::of`).

use super::{Enter, HitList, HitNode, Object, TraceStats};
use crate::math::{Bounds, EPSILON, FAR_AWAY, Ray};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOp {
    Union,
    Intersect,
    Difference,
}

#[derive(Debug)]
pub struct Csg {
    pub op: CsgOp,
    pub a: Object,
    pub b: Object,
    /// Worked out once, as the operands cannot change: a box test starts
    /// every ray's visit.
    bounds: Option<Bounds>,
    depth: u32,
}

fn set_enter(h: &mut HitList, entering: bool) {
    h.enter = if entering {
        Enter::Entering
    } else {
        Enter::Exiting
    };
}

impl Csg {
    pub fn new(op: CsgOp, a: Object, b: Object) -> Csg {
        let bounds = match op {
            CsgOp::Union => a.bounds().zip(b.bounds()).map(|(x, y)| x.union(&y)),
            CsgOp::Intersect => match (a.bounds(), b.bounds()) {
                (Some(x), Some(y)) => Some(x.intersection(&y)),
                (x, y) => x.or(y),
            },
            CsgOp::Difference => a.bounds(),
        };
        let depth = 1 + a.depth().max(b.depth()) as u32;
        Csg {
            op,
            a,
            b,
            bounds,
            depth,
        }
    }

    /// How deep the tree below the combination goes.
    pub fn depth(&self) -> usize {
        self.depth as usize
    }

    /// The combination of two or more operands, as a balanced tree so that
    /// many operands do not nest deeply: `A - B - C` is `A - (B u C)`,
    /// which is the same solid as `(A - B) - C`.
    pub fn of(op: CsgOp, mut operands: Vec<Object>) -> Option<Csg> {
        if operands.len() < 2 {
            return None;
        }
        if op == CsgOp::Difference {
            let rest = operands.split_off(1);
            let first = operands.pop().expect("one operand left");
            return Some(Csg::new(op, first, balanced(CsgOp::Union, rest)));
        }
        let rest = operands.split_off(operands.len() / 2);
        Some(Csg::new(op, balanced(op, operands), balanced(op, rest)))
    }

    pub fn bounds(&self) -> Option<Bounds> {
        self.bounds
    }

    pub(super) fn intersect<'a>(
        &'a self,
        ray: &Ray,
        hits: &mut HitList<'a>,
        mindist: f64,
        maxdist: &mut f64,
        stats: &mut TraceStats,
    ) -> bool {
        let mut h1 = HitList::new();
        let mut h2 = HitList::new();
        let mut d1 = FAR_AWAY;
        let mut d2 = FAR_AWAY;
        let hit1 = super::intersect(&self.a, ray, &mut h1, mindist, &mut d1, stats);
        if !hit1 && self.op != CsgOp::Union {
            return false;
        }
        let hit2 = super::intersect(&self.b, ray, &mut h2, mindist, &mut d2, stats);
        if !hit2 && (self.op == CsgOp::Intersect || (h1.is_empty() && self.op == CsgOp::Union)) {
            return false;
        }
        if d1 > d2 && self.op != CsgOp::Difference {
            std::mem::swap(&mut h1, &mut h2);
            std::mem::swap(&mut d1, &mut d2);
        }
        let found = match self.op {
            CsgOp::Union => union(ray, h1, h2, d1, d2, stats),
            CsgOp::Intersect => intersection(ray, h1, h2, d1, d2, stats),
            CsgOp::Difference => difference(ray, h1, h2, d1, d2, stats),
        };
        let Some((h, d)) = found else {
            return false;
        };
        if d < mindist || d > *maxdist {
            return false;
        }
        *hits = h;
        *maxdist = d;
        true
    }
}

/// One object combining `operands` (at least one) with `op`.
fn balanced(op: CsgOp, mut operands: Vec<Object>) -> Object {
    if operands.len() == 1 {
        return operands.pop().expect("one operand");
    }
    let rest = operands.split_off(operands.len() / 2);
    let c = Csg::new(op, balanced(op, operands), balanced(op, rest));
    Object::new(super::ObjKind::Csg(Box::new(c)))
}

/// The operand's next hit beyond `from`, as a fresh hit list.
fn next_hit<'a>(
    operand: HitNode<'a>,
    ray: &Ray,
    from: f64,
    stats: &mut TraceStats,
) -> Option<(HitList<'a>, f64)> {
    let mut h = HitList::new();
    let mut d = FAR_AWAY;
    operand
        .intersect(ray, &mut h, from + EPSILON, &mut d, stats)
        .then_some((h, d))
}

fn union<'a>(
    ray: &Ray,
    mut h1: HitList<'a>,
    mut h2: HitList<'a>,
    mut d1: f64,
    mut d2: f64,
    stats: &mut TraceStats,
) -> Option<(HitList<'a>, f64)> {
    loop {
        if h2.is_empty() || h2.entering() {
            let e = h1.entering();
            set_enter(&mut h1, e);
            return Some((h1, d1));
        }
        match next_hit(h1.top(), ray, d2, stats) {
            None => {
                set_enter(&mut h2, false);
                return Some((h2, d2));
            }
            Some((hn, dn)) => {
                // The old second hit becomes the nearer one.
                h1 = h2;
                d1 = d2;
                h2 = hn;
                d2 = dn;
            }
        }
    }
}

fn intersection<'a>(
    ray: &Ray,
    mut h1: HitList<'a>,
    mut h2: HitList<'a>,
    mut d1: f64,
    mut d2: f64,
    stats: &mut TraceStats,
) -> Option<(HitList<'a>, f64)> {
    loop {
        if !h2.entering() {
            let e = h1.entering();
            set_enter(&mut h1, e);
            return Some((h1, d1));
        }
        let (hn, dn) = next_hit(h1.top(), ray, d2, stats)?;
        h1 = h2;
        d1 = d2;
        h2 = hn;
        d2 = dn;
    }
}

fn difference<'a>(
    ray: &Ray,
    mut h1: HitList<'a>,
    mut h2: HitList<'a>,
    mut d1: f64,
    mut d2: f64,
    stats: &mut TraceStats,
) -> Option<(HitList<'a>, f64)> {
    loop {
        if d1 < d2 {
            if h2.is_empty() || h2.entering() {
                let e = h1.entering();
                set_enter(&mut h1, e);
                return Some((h1, d1));
            }
            let (hn, dn) = next_hit(h1.top(), ray, d2, stats)?;
            h1 = hn;
            d1 = dn;
        } else {
            if h1.is_empty() {
                return None;
            }
            if !h1.entering() {
                // Inside A, leaving B: the surface is B's, seen from inside.
                let e = !h2.entering();
                set_enter(&mut h2, e);
                return Some((h2, d2));
            }
            match next_hit(h2.top(), ray, d1, stats) {
                None => {
                    set_enter(&mut h1, true);
                    return Some((h1, d1));
                }
                Some((hn, dn)) => {
                    h2 = hn;
                    d2 = dn;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Prim;
    use crate::math::{Vec3, vec3};
    use crate::object::ObjKind;

    fn ball(x: f64) -> Object {
        Object::new(ObjKind::Prim(Prim::Sphere(
            crate::geom::Sphere::new(1.0, vec3(x, 0.0, 0.0)).unwrap(),
        )))
    }

    /// Two unit balls centred at x = 0 and x = 1, overlapping on [0, 1].
    fn pair(op: CsgOp) -> Csg {
        Csg::new(op, ball(0.0), ball(1.0))
    }

    /// First hit along the ray from `from` in direction `dir`: distance and
    /// whether it is an entry.
    fn first(c: &Csg, from: Vec3, dir: Vec3) -> Option<(f64, bool)> {
        let ray = Ray::new(from, dir, 0.0);
        let mut h = HitList::new();
        let mut d = FAR_AWAY;
        c.intersect(&ray, &mut h, EPSILON, &mut d, &mut TraceStats::default())
            .then(|| (d, h.entering()))
    }

    const PLUS_X: Vec3 = vec3(1.0, 0.0, 0.0);

    fn close(a: Option<(f64, bool)>, d: f64, enter: bool) -> bool {
        a.is_some_and(|(x, e)| (x - d).abs() < 1e-9 && e == enter)
    }

    #[test]
    fn union_inside_outside_table() {
        let u = pair(CsgOp::Union);
        // From outside: enter the first ball at x = -1.
        assert!(close(first(&u, vec3(-5.0, 0.0, 0.0), PLUS_X), 4.0, true));
        // From inside the overlap: the surface is where the second ball
        // ends, x = 2 (the first ball's exit at x = 1 is inside the union).
        assert!(close(first(&u, vec3(0.5, 0.0, 0.0), PLUS_X), 1.5, false));
        // Missing both.
        assert!(first(&u, vec3(-5.0, 3.0, 0.0), PLUS_X).is_none());
    }

    #[test]
    fn intersection_inside_outside_table() {
        let i = pair(CsgOp::Intersect);
        // The lens spans x in [0, 1]: from outside, enter at x = 0.
        assert!(close(first(&i, vec3(-5.0, 0.0, 0.0), PLUS_X), 5.0, true));
        // From inside it, leave at x = 1.
        assert!(close(first(&i, vec3(0.5, 0.0, 0.0), PLUS_X), 0.5, false));
        // Through the first ball only (above the lens): no hit.
        assert!(first(&i, vec3(-5.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)).is_none());
        assert!(first(&i, vec3(-0.8, -5.0, 0.0), vec3(0.0, 1.0, 0.0)).is_none());
    }

    #[test]
    fn difference_inside_outside_table() {
        let d = pair(CsgOp::Difference);
        // A minus B spans x in [-1, 0]: enter at -1, leave at 0 where the
        // surface is B's, seen from inside A.
        assert!(close(first(&d, vec3(-5.0, 0.0, 0.0), PLUS_X), 4.0, true));
        assert!(close(first(&d, vec3(-0.5, 0.0, 0.0), PLUS_X), 0.5, false));
        // Coming from the other side through B first: the surface is B's
        // boundary at x = 0, entering the solid.
        let back = vec3(-1.0, 0.0, 0.0);
        assert!(close(first(&d, vec3(5.0, 0.0, 0.0), back), 5.0, true));
        // Inside B but outside A: nothing ahead along +x.
        assert!(first(&d, vec3(1.5, 0.0, 0.0), PLUS_X).is_none());
    }

    #[test]
    fn bounds_follow_the_operation() {
        let b = |op| pair(op).bounds().unwrap();
        assert_eq!(b(CsgOp::Union).min.x, -1.0);
        assert_eq!(b(CsgOp::Union).max.x, 2.0);
        assert_eq!(
            (b(CsgOp::Intersect).min.x, b(CsgOp::Intersect).max.x),
            (0.0, 1.0)
        );
        assert_eq!(
            (b(CsgOp::Difference).min.x, b(CsgOp::Difference).max.x),
            (-1.0, 1.0)
        );
    }
}
