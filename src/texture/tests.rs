//! Texture tests. Expected values come from rayshade's C formulas: either
//! worked by hand (comments show the steps) or printed by rayshade's own
//! noise.c compiled with drand48 and the texture formulas pasted around it.

#![allow(clippy::excessive_precision)]

use super::*;
use crate::geom::Sphere;
use crate::math::{Color, Matrix, rgb, vec3};
use crate::model::expr::Expr;
use crate::model::xform::XformStep;

fn white() -> Surface {
    Surface {
        amb: Color::WHITE,
        diff: Color::WHITE,
        spec: Color::WHITE,
        ..Surface::default()
    }
}

fn red() -> Surface {
    Surface {
        diff: rgb(1.0, 0.0, 0.0),
        ..Surface::default()
    }
}

/// Runs `f` on a shade point at model-space `pos` on a unit sphere, with
/// normal +z, identity transforms and a white surface.
fn at<R>(pos: Vec3, f: impl FnOnce(&mut ShadePoint) -> R) -> R {
    let prim = Prim::Sphere(Sphere::new(1.0, Vec3::ZERO).unwrap());
    let mut rng = Drand48::new(7);
    let mut pt = ShadePoint {
        prim: &prim,
        ray: Ray::new(vec3(0.0, 0.0, 10.0), vec3(0.0, 0.0, -1.0), 0.0),
        pos,
        norm: vec3(0.0, 0.0, 1.0),
        gnorm: vec3(0.0, 0.0, 1.0),
        surf: white(),
        prim2model: Transform::IDENTITY,
        world2model: Transform::IDENTITY,
        now: Instant::default(),
        rng: &mut rng,
    };
    f(&mut pt)
}

fn plain(texture: Texture) -> Vec<TextureInstance> {
    vec![TextureInstance {
        texture,
        xform: None,
    }]
}

fn n3(a: f64, b: f64, c: f64) -> [Expr; 3] {
    [Expr::Num(a), Expr::Num(b), Expr::Num(c)]
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

fn close_v(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-12
}

#[test]
fn checker_alternates_unit_cubes() {
    let tex = plain(Texture::Checker(Checker::new(red())));
    // Cell indices: x > 0 -> trunc(x), else trunc(1 - x).
    // (0.5, 0.5, 0.5): 0 + 0 + 0 even -> unchanged.
    assert_eq!(
        at(vec3(0.5, 0.5, 0.5), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        white()
    );
    // (1.5, 0.5, 0.5): 1 -> odd -> red.
    assert_eq!(
        at(vec3(1.5, 0.5, 0.5), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        red()
    );
    // (-0.5, 0.5, 0.5): trunc(1.5) = 1 -> red; (-1.5, ...): trunc(2.5) = 2 -> unchanged.
    assert_eq!(
        at(vec3(-0.5, 0.5, 0.5), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        red()
    );
    assert_eq!(
        at(vec3(-1.5, 0.5, 0.5), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        white()
    );
    // (1.5, 1.5, -0.2): 1 + 1 + trunc(1.2) = 3 -> red.
    assert_eq!(
        at(vec3(1.5, 1.5, -0.2), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        red()
    );
}

#[test]
fn texture_transform_acts_inversely_on_the_point() {
    // `checker red scale 2 2 2`: model (3, 1, 1) is texture (1.5, .5, .5),
    // an odd cell; model (1.5, .5, .5) is texture (.75, .25, .25), even.
    let tex = vec![TextureInstance {
        texture: Texture::Checker(Checker::new(red())),
        xform: Some(Xform::new(vec![XformStep::Scale(n3(2.0, 2.0, 2.0))]).unwrap()),
    }];
    assert_eq!(
        at(vec3(3.0, 1.0, 1.0), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        red()
    );
    assert_eq!(
        at(vec3(1.5, 0.5, 0.5), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        white()
    );
    // An animated translation follows `now`: translate (time, 0, 0) at time
    // 1 moves model (1.5, .5, .5) to texture (.5, .5, .5), an even cell.
    let anim = vec![TextureInstance {
        texture: Texture::Checker(Checker::new(red())),
        xform: Some(
            Xform::new(vec![XformStep::Translate([
                Expr::Time,
                Expr::Num(0.0),
                Expr::Num(0.0),
            ])])
            .unwrap(),
        ),
    }];
    let s = at(vec3(1.5, 0.5, 0.5), |pt| {
        pt.now = Instant {
            time: 1.0,
            frame: 0.0,
        };
        apply(&anim, pt);
        pt.surf.clone()
    });
    assert_eq!(s, white());
}

#[test]
fn text_space_composes_like_rayshade() {
    let prim = Prim::Sphere(Sphere::new(1.0, Vec3::ZERO).unwrap());
    let mut rng = Drand48::new(1);
    let p2m = Transform::new(Matrix::translation(vec3(1.0, 0.0, 0.0))).unwrap();
    let w2m = Transform::new(Matrix::scale(vec3(3.0, 3.0, 3.0))).unwrap();
    let pt = ShadePoint {
        prim: &prim,
        ray: Ray::new(Vec3::ZERO, vec3(0.0, 0.0, 1.0), 0.0),
        pos: Vec3::ZERO,
        norm: vec3(0.0, 0.0, 1.0),
        gnorm: vec3(0.0, 0.0, 1.0),
        surf: Surface::default(),
        prim2model: p2m,
        world2model: w2m,
        now: Instant::default(),
        rng: &mut rng,
    };
    let x = Xform::new(vec![XformStep::Scale(n3(2.0, 2.0, 2.0))]).unwrap();
    let s = TextSpace::new(Some(&x), &pt);
    // model2text is the inverse of the texture's transformation.
    assert!(close_v(
        s.model2text.fwd.point(vec3(2.0, 4.0, 6.0)),
        vec3(1.0, 2.0, 3.0)
    ));
    // prim2text = model2text then prim2model (rayshade's TransCompose order):
    // p -> p / 2 -> p / 2 + (1, 0, 0).
    assert!(close_v(
        s.prim2text.fwd.point(vec3(2.0, 2.0, 2.0)),
        vec3(2.0, 1.0, 1.0)
    ));
    assert!(close_v(
        s.prim2text.inv.point(vec3(2.0, 1.0, 1.0)),
        vec3(2.0, 2.0, 2.0)
    ));
    assert!(close_v(
        s.world2text.fwd.point(vec3(2.0, 0.0, 0.0)),
        vec3(3.0, 0.0, 0.0)
    ));
    // Without a transformation, texture and model space coincide.
    let s = TextSpace::new(None, &pt);
    assert_eq!(s.model2text, Transform::IDENTITY);
    assert_eq!(s.prim2text, p2m);
    assert_eq!(s.world2text, w2m);
}

#[test]
fn marble_scales_colors() {
    // Marble(0, 0, 0) = 0.33900768759140892 (C program).
    let tex = plain(Texture::Marble(Marble::new(None)));
    let s = at(Vec3::ZERO, |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    assert!((s.diff.r - 0.33900768759140892).abs() < 1e-15);
    assert!((s.amb.b - 0.33900768759140892).abs() < 1e-15);
    assert_eq!(s.spec, Color::WHITE);

    // With a colormap: index (int)(255 * 0.339...) = (int)86.447 = 86.
    let colors = (0..256).map(|i| rgb(i as f64 / 255.0, 0.5, 1.0)).collect();
    let map = Colormap::from_colors(colors).unwrap();
    let tex = plain(Texture::Marble(Marble::new(Some(map))));
    let s = at(Vec3::ZERO, |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    assert_eq!(s.diff, rgb(86.0 / 255.0, 0.5, 1.0));
    assert_eq!(s.amb, rgb(86.0 / 255.0, 0.5, 1.0));
}

#[test]
fn wood_matches_c_formula() {
    // WoodApply on a white surface, printed by the C harness.
    let cases = [
        (
            vec3(0.5, 0.25, 0.125),
            rgb(
                0.16493963104744555,
                0.11326738551654594,
                0.12577720427579508,
            ),
        ),
        (
            vec3(1.3, -2.7, 0.4),
            rgb(0.50295436875587962, 0.3395628589423913, 0.37971887522309677),
        ),
        (
            vec3(-3.21, 4.5, 7.77),
            rgb(
                0.055635483417253863,
                0.040783364995668904,
                0.044035067315211542,
            ),
        ),
        (
            vec3(10.1, 20.2, -30.3),
            rgb(0.414275915571655, 0.29179155166259896, 0.32056506828034587),
        ),
    ];
    let tex = plain(Texture::Wood(Wood::new()));
    for (p, c) in cases {
        let s = at(p, |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        });
        assert!(
            close(s.diff.r, c.r) && close(s.diff.g, c.g) && close(s.diff.b, c.b),
            "{p:?}: {:?}",
            s.diff
        );
        assert_eq!(s.amb, s.diff);
    }
}

#[test]
fn stripe_with_planar_mapping() {
    let tex = plain(Texture::Stripe(Stripe::new(
        red(),
        0.1,
        3.0,
        Mapping::planar(None, None).unwrap(),
    )));
    // u = x, v = y. u = .05 < width: the stripe's surface.
    let s = at(vec3(0.05, 0.5, 0.0), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    assert_eq!(s, red());
    // Interior: nothing changes.
    let (s, n) = at(vec3(0.5, 0.5, 0.0), |pt| {
        apply(&tex, pt);
        (pt.surf.clone(), pt.norm)
    });
    assert_eq!((s, n), (white(), vec3(0.0, 0.0, 1.0)));
    // u = .15, v = .5: left slope, fu = -3, fv = 0. dpdu = x, dpdv = y, so
    // the bump adds fu * (z cross y) = -3 * (-1, 0, 0): normal (3, 0, 1)/sqrt10.
    let n = at(vec3(0.15, 0.5, 0.0), |pt| {
        apply(&tex, pt);
        pt.norm
    });
    let k = 10f64.sqrt();
    assert!(close_v(n, vec3(3.0 / k, 0.0, 1.0 / k)), "{n:?}");
}

#[test]
fn bump_adds_scaled_vector_noise() {
    // DNoise3(.5, .25, .125) = (0.0509..., -0.2687..., 0.5803...) (C program);
    // the normal becomes normalize(z + 0.5 * d).
    let d = vec3(
        0.050910239107906818,
        -0.2687104744836688,
        0.58032905915752053,
    );
    let tex = plain(Texture::Bump(Bump::new(0.5)));
    let n = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.norm
    });
    assert!(close_v(n, (vec3(0.0, 0.0, 1.0) + d * 0.5).normalized()));
}

#[test]
fn fbm_offsets_and_scales() {
    // fBm(.5, .25, .125) with h = .5 (omega = 2^-1), lambda 2, 4 octaves is
    // 0.24187940824776888 (C program); val = 0.1 + 2 * (fbm - 0) = 0.5837588...
    let tex = plain(Texture::Fbm(Fbm::new(0.1, 2.0, 0.5, 2.0, 4, 0.0, None)));
    let s = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    let val = 0.1 + 2.0 * 0.24187940824776888;
    assert!(close(s.diff.g, val) && close(s.amb.r, val));
    // Above the sample, the threshold clamps to the offset.
    let tex = plain(Texture::Fbm(Fbm::new(0.1, 2.0, 0.5, 2.0, 4, 0.5, None)));
    let s = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    assert_eq!(s.diff, Color::gray(0.1));
}

#[test]
fn sky_maps_fbm_to_opacity() {
    // omega = 0.5 so maxval = 2; It = (2 + 0.24187940824776888) * .5 / 2
    // = 0.56046985206194222; between lthresh .5 and cthresh .7: (It - .5) / .2.
    let tex = plain(Texture::Sky(Sky::new(0.0, 0.5, 2.0, 4, 0.7, 0.5)));
    let s = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    let it = ((2.0 + 0.24187940824776888) * 0.5 / 2.0 - 0.5) / (0.7 - 0.5);
    assert!(close(s.transp, 1.0 - it) && close(s.diff.r, it));
}

#[test]
fn cloud_is_invisible_from_inside() {
    let tex = plain(Texture::Cloud(Cloud::new(0.5, 0.5, 2.0, 4, 0.3, 0.6, 0.2)));
    let s = at(vec3(0.0, 0.0, 1.0), |pt| {
        pt.ray.pos = vec3(0.0, 0.0, 0.5);
        apply(&tex, pt);
        pt.surf.clone()
    });
    assert_eq!((s.transp, s.diff, s.amb), (1.0, Color::BLACK, Color::BLACK));
}

#[test]
fn cloud_limb_and_density() {
    // Ray from (0, 0, 10) straight down hits the centre of the disc:
    // d = 10, beta = sqrt(99)/10, alpha = 1, so limb = 1. With h = .5,
    // beta_h = 2 and maxval = -1: It = clamp((-1 + f) * .5 / -1), f = fBm at
    // (.5, .25, .125) = 0.24187940824776888; transp = 1 - (It - .3) / .2.
    let tex = plain(Texture::Cloud(Cloud::new(0.5, 0.5, 2.0, 4, 0.3, 0.6, 0.2)));
    let s = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    let it = (-1.0f64 + 0.24187940824776888) * 0.5 / -1.0;
    let transp = (1.0 - (it - 0.3 - 0.3 * 0.0) / 0.2).clamp(0.0, 1.0);
    assert!(close(s.transp, transp), "{} vs {transp}", s.transp);
    assert!(close(s.diff.r, (1.0 - transp) * (1.0 - 0.5 + 0.5 * it)));
    assert!(close(s.amb.g, 1.0 - transp));
}

#[test]
fn mount_indexes_by_height_and_slope() {
    // Chaos(p, 7) at (.5, .25, .125) = 0.24772781599313021 (C program).
    // index = (z + turb * chaos - slope * (1 - nz)) * 256 with turb .5,
    // slope 1, nz = 1: (0.125 + 0.1238639...) * 256 = 63.71 -> 63.
    let colors = (0..256).map(|i| Color::gray(i as f64 / 255.0)).collect();
    let map = Colormap::from_colors(colors).unwrap();
    let tex = plain(Texture::Mount(Mount::new(map, 0.5, 1.0)));
    let s = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    assert_eq!(s.diff, Color::gray(63.0 / 255.0));
    assert_eq!(s.spec, Color::gray(63.0 / 255.0));
}

#[test]
fn blotch_blends_above_the_mix_level() {
    // Noise3(.5, .25, .125) = 0.050910239107906818; mix 0: w = 0.0509...,
    // surface = white * (1 - w) + red * w.
    let tex = plain(Texture::Blotch(Blotch::new(0.0, red())));
    let s = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.surf.clone()
    });
    let w = 0.050910239107906818;
    assert!(close(s.diff.r, 1.0 - w + w) && close(s.diff.g, 1.0 - w) && close(s.amb.r, 1.0 - w));
    // Mix above the noise: unchanged.
    let tex = plain(Texture::Blotch(Blotch::new(0.2, red())));
    assert_eq!(
        at(vec3(0.5, 0.25, 0.125), |pt| {
            apply(&tex, pt);
            pt.surf.clone()
        }),
        white()
    );
}

#[test]
fn gloss_jitters_the_normal() {
    // Glossiness 1: no perturbation at all, but two numbers are drawn.
    let tex = plain(Texture::Gloss(Gloss::new(1.0)));
    let (n, next) = at(vec3(0.0, 0.0, 1.0), |pt| {
        apply(&tex, pt);
        (pt.norm, pt.rng.next_f64())
    });
    let mut r = Drand48::new(7);
    r.next_f64();
    r.next_f64();
    assert_eq!(n, vec3(0.0, 0.0, 1.0));
    assert_eq!(next, r.next_f64());
    // Glossiness .5, sample 3 of 2x2: jit = 1, x = r0 - 1 + 1, y = r1 - 1 + 1;
    // with normal z, (-n.y, n.x, 0) vanishes so the frame is u = (n.z, 0,
    // -n.x) = x, v = z cross x = y.
    let tex = plain(Texture::Gloss(Gloss::new(0.5)));
    let n = at(vec3(0.0, 0.0, 1.0), |pt| {
        let s = SampleIndex {
            sample: 3,
            sidesamples: 2,
        };
        apply_sampled(&tex, pt, s);
        pt.norm
    });
    let mut r = Drand48::new(7);
    let (x, y) = (r.next_f64(), r.next_f64());
    let expect = vec3(0.5 * x, 0.5 * y, 1.0).normalized();
    assert!(close_v(n, expect), "{n:?} vs {expect:?}");
}

#[test]
fn fbmbump_does_not_renormalize() {
    // One octave: VfBm = DNoise3; norm += offset + d * scale.
    let d = vec3(
        0.050910239107906818,
        -0.2687104744836688,
        0.58032905915752053,
    );
    let tex = plain(Texture::FbmBump(FbmBump::new(0.1, 2.0, 0.5, 2.0, 1)));
    let n = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.norm
    });
    assert!(close_v(
        n,
        vec3(0.1 + d.x * 2.0, 0.1 + d.y * 2.0, 1.0 + 0.1 + d.z * 2.0)
    ));
}

#[test]
fn windy_keeps_the_normal_unit() {
    let tex = plain(Texture::Windy(Windy::new(
        1.0, 0.5, 2.0, 4.0, 3, 1.0, 0.2, 0.3,
    )));
    let n = at(vec3(0.5, 0.25, 0.125), |pt| {
        apply(&tex, pt);
        pt.norm
    });
    assert!(close(n.length(), 1.0) && n != vec3(0.0, 0.0, 1.0));
}

#[test]
fn surface_blend_weights_every_field() {
    let mut a = white();
    let b = red();
    surface_blend(&mut a, &b, 0.75, 0.25);
    assert_eq!(a.diff, rgb(1.0, 0.75, 0.75));
    assert_eq!(a.amb, Color::gray(0.75));
    assert_eq!(a.srexp, 15.0);
    // A negligible weight for b leaves a unchanged.
    let mut c = white();
    surface_blend(&mut c, &b, 1.0, 1e-6);
    assert_eq!(c, white());
}
