//! TEMPORARY cross-check against the C code (to be deleted).
use super::*;
use crate::math::EPSILON;
use std::io::Write;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = vec3(self.next() * 2.0 - 1.0, self.next() * 2.0 - 1.0, self.next() * 2.0 - 1.0);
            if v.dot(v) > 0.01 && v.dot(v) <= 1.0 {
                return v.normalized();
            }
        }
    }
}

fn v2(u: f64, v: f64) -> Vec2 {
    Vec2 { u, v }
}

#[test]
#[ignore]
fn cross_check_with_c() {
    // bumpy field
    let n = 40i32;
    let mut bytes = n.to_le_bytes().to_vec();
    for y in 0..n {
        for x in 0..n {
            let (fx, fy) = (x as f64 / 39.0, y as f64 / 39.0);
            let z = 0.3 + 0.2 * (7.0 * fx).sin() * (5.0 * fy).cos();
            let z = if (x, y) == (20, 20) || (x, y) == (3, 30) { -1000.0 } else { z as f32 };
            bytes.extend_from_slice(&z.to_le_bytes());
        }
    }
    std::fs::write("/tmp/rsc/bumpy.hf", &bytes).unwrap();
    let a = vec3(2.0, -3.0, 0.5);
    let b = vec3(4.0, -3.0, 0.5);
    let c = vec3(3.0, -1.5, 2.0);
    let prims = vec![
        Prim::torus(1.5, 0.4, vec3(-2.5, 0.0, 0.4), vec3(0.0, 0.0, 1.0)).unwrap(),
        Prim::torus(1.0, 0.25, vec3(-2.5, 0.0, 1.5), vec3(1.0, 0.0, 1.0)).unwrap(),
        Prim::cone(1.0, vec3(2.0, 0.0, 0.0), 0.3, vec3(2.0, 0.0, 2.5)).unwrap(),
        Prim::cylinder(0.6, vec3(0.0, 3.0, 0.0), vec3(0.0, 3.0, 2.0)).unwrap(),
        Prim::blob(
            0.5,
            &[
                MetaBall { strength: 1.0, radius: 1.2, center: vec3(0.0, 0.0, 0.0) },
                MetaBall { strength: 0.8, radius: 1.0, center: vec3(0.9, 0.2, 0.1) },
                MetaBall { strength: 1.2, radius: 0.9, center: vec3(-0.5, 0.7, -0.3) },
            ],
        )
        .unwrap(),
        Prim::height_field(std::path::Path::new("/work/shared/conformance/scenes/features/hill.hf")).unwrap(),
        Prim::height_field(std::path::Path::new("/tmp/rsc/bumpy.hf")).unwrap(),
        Prim::triangle([a, b, c], false).unwrap(),
        Prim::triangle_uv(
            [a, b, c],
            [vec3(0.0, 0.0, 1.0), vec3(0.0, 0.0, 1.0), vec3(-1.0, 1.0, 1.0)],
            [v2(0.0, 0.0), v2(1.0, 0.0), v2(0.5, 1.0)],
            false,
        )
        .unwrap(),
        Prim::polygon(
            &[
                vec3(-1.0, -3.0, 0.01),
                vec3(1.0, -3.0, 0.01),
                vec3(1.5, -2.0, 0.01),
                vec3(0.0, -1.0, 0.01),
                vec3(-1.5, -2.0, 0.01),
            ],
            false,
        )
        .unwrap(),
        Prim::disc(1.0, vec3(2.0, 0.0, 0.0), vec3(0.0, 0.0, -1.0)).unwrap(),
        Prim::aabox(vec3(-1.0, -1.0, -1.0), vec3(1.0, 2.0, 3.0)).unwrap(),
        Prim::plane(Vec3::ZERO, vec3(0.0, 0.0, 1.0)).unwrap(),
        Prim::phong_triangle(
            [a, b, c],
            [vec3(0.0, 0.0, -1.0), vec3(0.2, 0.0, -1.0), vec3(0.0, 0.3, -1.0)],
            false,
        )
        .unwrap(),
    ];
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut qs = Vec::new();
    let per = 3000;
    for (id, p) in prims.iter().enumerate() {
        let bb = if p.is_unbounded() {
            Bounds::new(vec3(-3.0, -3.0, -1.0), vec3(3.0, 3.0, 1.0))
        } else {
            p.bounds()
        };
        let ctr = bb.centroid();
        let ext = (bb.max - bb.min).length() * 0.5 + 0.01;
        for k in 0..per {
            let (o, d) = if k % 4 == 3 {
                let o = ctr + rng.unit() * (ext * 0.5 * rng.next());
                (o, rng.unit())
            } else {
                let o = ctr + rng.unit() * (ext * 2.5);
                let t = ctr + rng.unit() * (ext * 0.7 * rng.next());
                (o, (t - o).normalized())
            };
            // some axis-aligned rays
            let d = if k % 50 == 7 { vec3(0.0, 0.0, -1.0) } else if k % 50 == 9 { vec3(d.x, 0.0, d.z).normalized() } else { d };
            qs.push((id, Ray::new(o, d, 0.0), EPSILON, 1.0e14));
        }
    }
    let mut input = String::new();
    for (id, r, mn, mx) in &qs {
        let f = |x: f64| format!("{:x}", x.to_bits());
        input += &format!(
            "{} {} {} {} {} {} {} {} {}\n",
            id, f(r.pos.x), f(r.pos.y), f(r.pos.z), f(r.dir.x), f(r.dir.y), f(r.dir.z), f(*mn), f(*mx)
        );
    }
    let mut child = std::process::Command::new("/tmp/rsc/harness")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), qs.len());
    let mut stats = vec![[0usize; 6]; prims.len()]; // hits, hit-mismatch, dist-inexact, normal-inexact, uv-inexact, dp-inexact
    let mut maxrel = vec![0f64; prims.len()];
    let mut shown = 0;
    for ((id, r, mn, mx), line) in qs.iter().zip(&lines) {
        let w: Vec<&str> = line.split_whitespace().collect();
        let hb = |i: usize| f64::from_bits(u64::from_str_radix(w[i], 16).unwrap());
        let p = &prims[*id];
        let got = p.intersect(r, *mn, *mx);
        let chit = w[1] == "1";
        let s = &mut stats[*id];
        if got.is_some() != chit {
            s[1] += 1;
            if shown < 20 {
                shown += 1;
                eprintln!("prim {id}: rust {got:?} c {} ray {:?}", if chit { hb(2) } else { -1.0 }, r);
            }
            continue;
        }
        let Some(t) = got else { continue };
        s[0] += 1;
        let ct = hb(2);
        if t.to_bits() != ct.to_bits() {
            s[2] += 1;
            maxrel[*id] = maxrel[*id].max(((t - ct) / ct).abs());
        }
        let pos = r.at(t);
        let nn = p.normal(pos);
        let uv = p.uv(pos, nn.shading);
        let cn = vec3(hb(3), hb(4), hb(5));
        let cg = vec3(hb(6), hb(7), hb(8));
        if nn.shading != cn || nn.geometric != cg || nn.smooth != (w[17] == "1") {
            s[3] += 1;
            if (nn.shading - cn).length() > 1e-6 && shown < 40 {
                shown += 1;
                eprintln!("prim {id}: normal {:?} vs {cn:?} / {cg:?}", nn);
            }
        }
        if uv.uv.u != hb(9) || uv.uv.v != hb(10) {
            s[4] += 1;
            if ((uv.uv.u - hb(9)).abs() > 1e-9 || (uv.uv.v - hb(10)).abs() > 1e-9) && shown < 60 {
                shown += 1;
                eprintln!("prim {id}: uv {:?} vs {} {}", uv.uv, hb(9), hb(10));
            }
        }
        if uv.dpdu != vec3(hb(11), hb(12), hb(13)) || uv.dpdv != vec3(hb(14), hb(15), hb(16)) {
            s[5] += 1;
            if shown < 80 {
                shown += 1;
                eprintln!("prim {id}: dp {:?} {:?} vs {:?} {:?}", uv.dpdu, uv.dpdv, vec3(hb(11), hb(12), hb(13)), vec3(hb(14), hb(15), hb(16)));
            }
        }
    }
    for (id, s) in stats.iter().enumerate() {
        eprintln!("prim {id:2} {:10}: hits {:5} hitdiff {:3} distdiff {:4} (maxrel {:.1e}) ndiff {:4} uvdiff {:4} dpdiff {:4}",
            prims[id].name(), s[0], s[1], s[2], maxrel[id], s[3], s[4], s[5]);
    }
}
