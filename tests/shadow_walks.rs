//! Shadow rays in scenes without transformations or transparent shadows
//! walk the hierarchies in whatever order is quickest
//! (`object::occluded_any_order`) rather than nearest boxes first. The
//! occluder found first then differs, and with it what the shadow cache
//! holds; the pixels must not. Each scene here is rendered both ways (the
//! nearest-first walk is what the renderer takes for a scene with a
//! transformation, which `Scene::untransformed` says) and the frames
//! compared bit for bit, with the number of blocked shadow rays.

use rayshade::random::Drand48;
use rayshade::{Overrides, RenderSettings, Renderer};

fn two_threads() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
}

/// Renders `text` with the any-order shadow walk and with the nearest-first
/// one, and requires the same frame and the same blocked shadow rays.
fn same_both_ways(name: &str, text: &str) {
    let mut parsed = rayshade::load_scene(name, text, &Default::default()).unwrap();
    assert!(
        parsed.scene.untransformed,
        "{name}: the scene has a transformation"
    );
    let settings = RenderSettings::resolve(&parsed.scene.settings, &Overrides::default()).unwrap();
    let pool = two_threads();
    let (free, free_stats) = {
        let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
        pool.install(|| renderer.render_frame(0, &|_| {}))
    };
    parsed.scene.untransformed = false;
    let (ordered, ordered_stats) = {
        let renderer = Renderer::new(&parsed.scene, &settings).unwrap();
        pool.install(|| renderer.render_frame(0, &|_| {}))
    };
    let s = &free_stats.shade;
    assert!(
        s.shadow_hits > s.shadow_rays / 20 && s.shadow_hits < s.shadow_rays,
        "{name}: {} of {} shadow rays blocked: the scene should shadow some",
        s.shadow_hits,
        s.shadow_rays
    );
    assert!(s.cache_hits > 0, "{name}: the shadow cache should be used");
    assert_eq!(s.shadow_rays, ordered_stats.shade.shadow_rays, "{name}");
    assert_eq!(s.shadow_hits, ordered_stats.shade.shadow_hits, "{name}");
    assert!(free.pixels == ordered.pixels, "{name}: pixels differ");
    assert_eq!(free.supersampled, ordered.supersampled, "{name}");
}

/// A fractal-like terrain of flat triangles under two low lights, so that
/// shadow rays cross many triangles of a ridge (several occluders a ray),
/// with a few spheres standing on it.
fn terrain(seed: u32) -> String {
    let mut r = Drand48::new(seed);
    let n = 24;
    let mut h = vec![vec![0.0f64; n + 1]; n + 1];
    for row in h.iter_mut() {
        for v in row.iter_mut() {
            *v = r.next_f64() * 0.9;
        }
    }
    let mut s = String::from(
        "eyep 0 -14 9\nlookp 0 0 0\nfov 40\nscreen 72 54\nsample 2 jitter\n\
         light 1 point -20 6 3\nlight .7 point 15 -9 4\nlight .3 directional 1 1 .4\n\
         surface ground diffuse .7 .6 .4 specular .2 .2 .2 specpow 20\n\
         surface ball diffuse .2 .3 .8 specular .5 .5 .5 specpow 40 reflect .3\n",
    );
    let at = |i: usize| i as f64 * 12.0 / n as f64 - 6.0;
    for i in 0..n {
        for j in 0..n {
            let p = |a: usize, b: usize| format!("{} {} {}", at(a), at(b), h[a][b]);
            s += &format!(
                "triangle ground {} {} {}\ntriangle ground {} {} {}\n",
                p(i, j),
                p(i + 1, j),
                p(i + 1, j + 1),
                p(i, j),
                p(i + 1, j + 1),
                p(i, j + 1)
            );
        }
    }
    for _ in 0..12 {
        let (x, y) = (r.next_f64() * 10.0 - 5.0, r.next_f64() * 10.0 - 5.0);
        s += &format!("sphere ball {} {x} {y} 1.2\n", 0.2 + r.next_f64() * 0.5);
    }
    s
}

/// Packed spheres, discs and cylinders (a cylinder's box is tested before
/// it), objects kept as objects, nested lists, CSG and an untransformed
/// instance of a named object, lit by a point, a spot and an area light.
fn assorted(seed: u32) -> String {
    let mut r = Drand48::new(seed);
    let mut s = String::from(
        "eyep 0 -16 7\nlookp 0 0 1\nfov 45\nscreen 64 48\nsample 2 jitter\n\
         light 1 point -8 -6 12\nlight .6 spot 6 -4 10  0 0 0  12 20 30\n\
         light .4 area -4 -4 9  4 -4 9 3  -4 4 9 3\n\
         surface a diffuse .8 .3 .3 specular .3 .3 .3 specpow 15\n\
         surface b diffuse .3 .8 .3 reflect .2 specular .4 .4 .4 specpow 30\n\
         plane a 0 0 0 0 0 1\n",
    );
    let mut c = || r.next_f64() * 10.0 - 5.0;
    let mut list = String::from("list\n");
    for k in 0..60 {
        let (x, y, z) = (c(), c(), (c() + 5.0) * 0.4);
        list += &match k % 4 {
            0 => format!("sphere b {} {x} {y} {z}\n", 0.3 + (z * 0.1)),
            1 => format!("disc a .6 {x} {y} {z} {} {} 1\n", c() * 0.1, c() * 0.1),
            2 => format!(
                "cylinder b .2 {x} {y} {z} {} {} {}\n",
                x + 1.0,
                y - 0.5,
                z + 1.5
            ),
            _ => format!("sphere a .4 {x} {y} {z}\n"),
        };
    }
    list += "list sphere b .5 -1 1 3 sphere b .5 1 -1 3 end\nend\n";
    s += &list;
    s += "name pair list sphere a .7 2 2 2.5 cylinder a .3 2 2 0 2 2 2 end\n";
    s += "object pair\n";
    s += "difference sphere b 1.5 -3 2 2 sphere b 1 -2.2 1.5 2.5 end\n";
    s += "box a -4 -1 0 -3 1 1.5\n";
    s
}

#[test]
fn terrains_shadow_the_same_in_any_order() {
    for seed in [1, 2, 3] {
        same_both_ways(&format!("terrain{seed}.ray"), &terrain(seed));
    }
}

#[test]
fn assorted_objects_shadow_the_same_in_any_order() {
    for seed in [4, 5] {
        same_both_ways(&format!("assorted{seed}.ray"), &assorted(seed));
    }
}
