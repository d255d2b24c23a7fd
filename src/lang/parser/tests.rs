//! The parser's tests: rayshade's grammar and binding rules on small scenes.

use super::*;
use crate::lang::cpp::Preprocessed;
use crate::light::LightKind;
use crate::math::{Color, rgb};
use crate::object::ObjKind;
use crate::object::csg::CsgOp;
use crate::scene::FilterKind;

fn parse_text(text: &str) -> PResult<Parsed> {
    let pre = Preprocessed::identity("t.ray", text.to_string());
    parse(&pre.text, &pre, &ParseOptions::default())
}

fn value_of(expr: &str) -> f64 {
    let p = parse_text(&format!("define x {expr}\nsphere 1 (x) 0 0\n")).unwrap();
    let ObjKind::Prim(prim) = &p.scene.world_children()[0].kind else {
        panic!()
    };
    prim.bounds().max.x - 1.0
}

#[test]
#[allow(clippy::approx_constant)]
fn expression_precedence_is_rayshades() {
    assert_eq!(value_of("(1 + 2 * 3)"), 7.0);
    assert_eq!(value_of("((1 + 2) * 3)"), 9.0);
    // Power binds tighter than unary minus and is right associative.
    assert_eq!(value_of("(0 - -2^2 + 5)"), 9.0);
    assert_eq!(value_of("(2^3^2 / 256)"), 2.0);
    assert_eq!(value_of("(7 % 4)"), 3.0);
    assert_eq!(value_of("(hypot(3, 4))"), 5.0);
    // Rayshade's rounded constants.
    assert_eq!(value_of("(pi)"), 3.141592);
    assert_eq!(value_of("(90 * dtor)"), 90.0 * 0.017453);
    assert_eq!(value_of("-1.5e1 "), -15.0);
}

#[test]
fn defined_names_compose() {
    let p = parse_text("define r 2\ndefine d (r * 2)\nsphere (d + r) 0 0 0\n").unwrap();
    let ObjKind::Prim(prim) = &p.scene.world_children()[0].kind else {
        panic!()
    };
    assert_eq!(prim.bounds().max.x, 6.0);
    let e = parse_text("define r 2\ndefine r 3\n").unwrap_err();
    assert!(e.message.contains("redefined"));
    let e = parse_text("sphere (q) 0 0 0\n").unwrap_err();
    assert!(e.message.contains("`q` is not defined"));
}

#[test]
fn time_only_allowed_in_transformations() {
    let e = parse_text("sphere (time) 0 0 0\n").unwrap_err();
    assert!(
        e.message.contains("cannot depend on `time`"),
        "{}",
        e.message
    );
    let p = parse_text("sphere 1 0 0 0 translate (time) 0 0\n").unwrap();
    assert!(
        p.scene.world_children()[0]
            .xform
            .as_ref()
            .unwrap()
            .is_animated()
    );
}

#[test]
fn integer_contexts_truncate() {
    let p = parse_text("screen 100.9 50.2\nsample 2.7\nsphere 1 0 0 0\n").unwrap();
    assert_eq!(p.scene.settings.resolution, Some((100, 50)));
    assert_eq!(p.scene.settings.samples, Some(2));
    // The atmosphere's index is read as an integer, as rayshade does.
    let p = parse_text("atmosphere 1.9 fog 1 1 1 1 1 1\nsphere 1 0 0 0\n").unwrap();
    assert_eq!(p.scene.atmosphere.index, 1.0);
}

#[test]
fn surfaces_bind_as_in_rayshade() {
    let text = "surface red diffuse 1 0 0\nsurface blue diffuse 0 0 1\n\
                applysurf red\nsphere 1 0 0 0\n\
                list\n sphere 1 2 0 0\n applysurf blue\n sphere 1 4 0 0\nend\n\
                sphere blue ambient .5 .5 .5 1 6 0 0\n";
    let p = parse_text(text).unwrap();
    let w = p.scene.world_children();
    let diff = |o: &Object| o.surf.as_ref().map(|s| s.diff);
    assert_eq!(
        diff(&w[0]),
        Some(rgb(1.0, 0.0, 0.0)),
        "applysurf at top level"
    );
    // The list takes the surface current where it is defined...
    assert_eq!(diff(&w[1]), Some(rgb(1.0, 0.0, 0.0)));
    let ObjKind::Aggregate(a) = &w[1].kind else {
        panic!()
    };
    // ...its first member has none of its own (inherits at shading)...
    assert!(a.children[0].surf.is_none());
    // ...and applysurf inside applies to what follows.
    assert_eq!(diff(&a.children[1]), Some(rgb(0.0, 0.0, 1.0)));
    // A modified copy keeps the rest of the named surface.
    let s = w[2].surf.as_ref().unwrap();
    assert_eq!((s.diff, s.amb), (rgb(0.0, 0.0, 1.0), Color::gray(0.5)));
}

#[test]
fn named_objects_and_instances() {
    let p =
        parse_text("name ball sphere 1 0 0 0\nobject ball translate 1 0 0\nobject ball\n").unwrap();
    let w = p.scene.world_children();
    assert_eq!(w.len(), 2, "the named object itself is not in the world");
    let (ObjKind::Instance(a), ObjKind::Instance(b)) = (&w[0].kind, &w[1].kind) else {
        panic!()
    };
    assert!(Arc::ptr_eq(a, b), "instances share the geometry");
    assert!(parse_text("object nothing\n").is_err());
}

#[test]
fn lights_in_rayshade_order_with_default() {
    let p = parse_text("sphere 1 0 0 0\n").unwrap();
    assert!(matches!(
        p.scene.lights[0].kind,
        LightKind::Directional { .. }
    ));
    let p = parse_text(
        "light 1 point 0 0 1\nlight .5 .5 .5 directional 0 0 1 noshadow\nlight .3 ambient\nsphere 1 0 0 0\n",
    )
    .unwrap();
    assert_eq!(p.scene.lights.len(), 2);
    assert!(!p.scene.lights[0].shadow, "the last defined comes first");
    assert_eq!(p.scene.ambient, Color::gray(0.3));
}

#[test]
fn instances_of_instances_are_counted_without_walking_every_copy() {
    let mut text = String::from("name l0 sphere .1 0 0 0\n");
    for level in 1..=12 {
        text += &format!("name l{level} list\n");
        for c in 0..10 {
            text += &format!("object l{} translate {c} 0 0\n", level - 1);
        }
        text += "end\n";
    }
    text += "object l12\n";
    let p = parse_text(&text).unwrap();
    assert_eq!(p.scene.world.prim_count(), 10u64.pow(12));
}

#[test]
fn long_constant_expressions_fold_as_they_are_read() {
    // A million-term sum is a running total (no deep tree to evaluate
    // or drop); one that depends on time is bounded instead.
    let sum = vec!["1"; 1_000_000].join("+");
    let p = parse_text(&format!("sphere ({sum}) 0 0 0\n")).unwrap();
    let ObjKind::Prim(_) = &p.scene.world_children()[0].kind else {
        panic!()
    };
    let times = vec!["time"; 20_000].join("+");
    let e = parse_text(&format!("sphere 1 0 0 0 translate ({times}) 0 0\n")).unwrap_err();
    assert!(e.message.contains("expression too long"), "{e}");
    // Folding keeps rayshade's left-to-right order.
    let p = parse_text("sphere 1 0 0 0\nprint (0.1+0.2-0.3*4/7)\n").unwrap();
    assert_eq!(p.prints[0], 0.1 + 0.2 - 0.3 * 4.0 / 7.0);
}

#[test]
fn a_scene_without_objects_is_refused() {
    for text in [
        "",
        "light 1 point 0 0 5\n",
        "list end\n",
        "name ball sphere 1 0 0 0\neyep 0 -5 0\n",
    ] {
        let e = parse_text(text).map(|_| ()).unwrap_err();
        assert!(
            e.message.starts_with("nothing to be rendered"),
            "{text:?}: {e}"
        );
        assert!(e.loc.is_some(), "{text:?}: names the file");
    }
    assert!(parse_text("name ball sphere 1 0 0 0\nobject ball\n").is_ok());
}

#[test]
fn empty_aggregates_and_degenerate_objects_warn() {
    let p = parse_text("list end\nsphere 0 0 0 0\nsphere 1 0 0 0\n").unwrap();
    assert_eq!(p.scene.world_children().len(), 1);
    assert_eq!(p.warnings.len(), 2);
    assert!(p.warnings[0].message.contains("null object"));
}

/// The one warning of a scene, with its line and column.
fn only_warning(text: &str, opts: &ParseOptions) -> Option<(String, u32, u32)> {
    let pre = Preprocessed::identity("t.ray", text.to_string());
    let p = parse(&pre.text, &pre, opts).unwrap();
    assert!(p.warnings.len() <= 1, "{:?}", p.warnings);
    p.warnings.first().map(|w| {
        let loc = w.loc.as_ref().unwrap();
        (w.message.clone(), loc.line, loc.col)
    })
}

#[test]
fn redefined_surfaces_warn_at_the_statement() {
    let text = "surface s1 diffuse 1 0 0\nsphere s1 1 0 0 0\n  surface s1 diffuse 0 1 0\n";
    let (m, line, col) = only_warning(text, &ParseOptions::default()).unwrap();
    assert_eq!((line, col), (3, 3));
    assert!(m.starts_with("surface `s1` redefined"), "{m}");
    // The earlier sphere keeps the first definition, as in rayshade.
    let p = parse_text(&format!("{text}sphere s1 1 0 0 0\n")).unwrap();
    let diff = |i: usize| p.scene.world_children()[i].surf.as_ref().unwrap().diff;
    assert_eq!((diff(0), diff(1)), (rgb(1.0, 0.0, 0.0), rgb(0.0, 1.0, 0.0)));
    assert_eq!(
        only_warning(
            "surface a\nsurface b\nsphere 1 0 0 0\n",
            &ParseOptions::default()
        ),
        None
    );
}

#[test]
fn vertex_normals_against_the_vertex_order_warn() {
    // Counter-clockwise seen from +z, normals toward -z.
    let down = "triangle 0 0 0 0 0 -1  1 0 0 0 0 -1  0 1 0 0 0 -1\n";
    let (m, line, col) = only_warning(down, &ParseOptions::default()).unwrap();
    assert_eq!((line, col), (1, 1));
    assert!(m.contains("inconsistent normals"), "{m}");
    let uv = "triangleuv 0 0 0 0 0 -1 0 0  1 0 0 0 0 -1 1 0  0 1 0 0 0 -1 0 1\n";
    assert!(only_warning(uv, &ParseOptions::default()).is_some());
    // Normals that agree, a flat triangle, and -f (which reverses the
    // normals without comparing them) say nothing.
    let up = "triangle 0 0 0 0 0 1  1 0 0 0 0 1  0 1 0 0 0 1\n";
    assert_eq!(only_warning(up, &ParseOptions::default()), None);
    assert_eq!(
        only_warning("triangle 0 0 0 1 0 0 0 1 0\n", &ParseOptions::default()),
        None
    );
    let flip = ParseOptions {
        flip_normals: true,
        ..Default::default()
    };
    assert_eq!(only_warning(down, &flip), None);
}

#[test]
fn csg_of_an_open_object_warns() {
    let (m, ..) = only_warning(
        "union sphere 1 0 0 0 disc 1 0 0 0 0 0 1 end\n",
        &ParseOptions::default(),
    )
    .unwrap();
    assert!(m.contains("a `disc`"), "{m}");
    // Aggregates count as closed, whatever they hold.
    assert_eq!(
        only_warning(
            "difference sphere 1 0 0 0 list disc 1 0 0 0 0 0 1 end end\n",
            &ParseOptions::default()
        ),
        None
    );
}

#[test]
fn a_zero_rotation_axis_warns() {
    let (m, line, col) = only_warning(
        "sphere 1 0 0 0\n  rotate 0 0 (1e-6) 30\n",
        &ParseOptions::default(),
    )
    .unwrap();
    assert_eq!((line, col), (2, 3));
    assert!(m.contains("degenerate rotation axis"), "{m}");
    assert_eq!(
        only_warning("sphere 1 0 0 0 rotate 0 0 1 30\n", &ParseOptions::default()),
        None
    );
}

#[test]
fn repeated_warnings_are_counted_once_with_the_first_place() {
    let mut text = String::from("surface s diffuse 1 1 1\n");
    for i in 0..1500 {
        text.push_str(&format!(
            "triangle s {i} 0 0 0 0 -1  {} 0 0 0 0 -1  {i} 1 0 0 0 -1\n",
            i + 1
        ));
        if i % 500 == 0 {
            text.push_str("surface s diffuse 1 1 1\n");
        }
    }
    let p = parse_text(&text).unwrap();
    let w: Vec<(u64, u32, &str)> = p
        .warnings
        .iter()
        .map(|w| (w.count, w.loc.as_ref().unwrap().line, w.message.as_str()))
        .collect();
    assert_eq!(
        w,
        [
            (1500, 2, "1500 triangles have inconsistent normals"),
            (3, 3, "surface `s` redefined 3 times"),
        ]
    );
    assert_eq!(
        p.warnings[0].to_string(),
        "warning: 1500 triangles have inconsistent normals; first at t.ray:2:1"
    );
}

#[test]
fn rayshade_3_scenes_get_a_note_and_4_0_mistakes_do_not() {
    let old =
        "eyep 0 -10 2\nsurface red\n .1 0 0  .7 0 0  .5 .5 .5\n 20 0 0 1\nsphere red 1 0 0 0\n";
    let e = parse_text(old).unwrap_err();
    assert_eq!(e.loc.as_ref().unwrap().line, 3);
    assert_eq!(e.note.as_deref(), Some(rayshade3::NOTE));
    assert!(e.to_string().ends_with(
        "= note: this looks like Rayshade 3.0 syntax; convert it to 4.0 with `rsconvert`, or render it with `--input rs3`"
    ));
    let e = parse_text("define box1\n box red 0 0 0 1 1 1\ndefend\n").unwrap_err();
    assert!(e.note.is_some(), "{e}");
    for new in [
        "surface red 1 0 0\nsphere red 1 0 0 0\n",
        "eyep 0 0\nsphere 1 0 0 0\n",
        "sphere 1 0 0 0\nlist\n",
    ] {
        let e = parse_text(new).unwrap_err();
        assert_eq!(e.note, None, "{e}");
    }
}

#[test]
fn csg_with_many_operands_is_balanced() {
    // A difference takes all the others from the first.
    let p = parse_text("difference sphere 2 0 0 0 sphere 1 1 0 0 sphere 1 -1 0 0 end\n").unwrap();
    let ObjKind::Csg(c) = &p.scene.world_children()[0].kind else {
        panic!()
    };
    assert!(matches!(c.a.kind, ObjKind::Prim(_)));
    let ObjKind::Csg(rest) = &c.b.kind else {
        panic!()
    };
    assert_eq!(rest.op, CsgOp::Union);
    // A union of 64 is 7 levels deep, not 64.
    let body = "sphere .1 0 0 0\n".repeat(64);
    let p = parse_text(&format!("union\n{body}end\n")).unwrap();
    assert_eq!(p.scene.world_children()[0].depth(), 7);
}

#[test]
fn nesting_is_limited_where_it_happens() {
    let deep = format!(
        "{}sphere 1 0 0 0\n{}",
        "list\n".repeat(100),
        "end\n".repeat(100)
    );
    let e = parse_text(&deep).unwrap_err();
    assert!(e.message.contains("nested"), "{}", e.message);
    assert_eq!(e.loc.unwrap().line, 33);
    let mut chain = String::from("name a0 sphere 1 0 0 0\n");
    for i in 1..100 {
        chain.push_str(&format!("name a{i} list object a{} end\n", i - 1));
    }
    assert!(parse_text(&chain).unwrap_err().message.contains("nested"));
}

#[test]
fn errors_say_what_was_expected_where() {
    let e = parse_text("eyep 0 0\nsphere 1 0 0 0\n").unwrap_err();
    let loc = e.loc.clone().unwrap();
    assert_eq!((loc.line, loc.col), (2, 1));
    assert!(
        e.message
            .contains("expected a number after `eyep`, found the keyword `sphere`"),
        "{}",
        e.message
    );
    let e = parse_text("define r 1\nbox 0 0 0 r 1 1\n").unwrap_err();
    assert!(e.message.contains("in parentheses"), "{}", e.message);
    // Where a surface may stand, a bare name is a surface name.
    let e = parse_text("define r 1\nsphere r 0 0 0\n").unwrap_err();
    assert!(
        e.message.contains("undefined surface `r`") && e.message.contains("`(r)`"),
        "{}",
        e.message
    );
}

#[test]
fn samples_synonym_and_options() {
    let p = parse_text(
        "samples 4 nojitter\nfilter gauss 2\ncontrast .1 .2 .3\ncutoff .5\nshadowtransp\nsphere 1 0 0 0\n",
    )
    .unwrap();
    let s = &p.scene.settings;
    assert_eq!((s.samples, s.jitter), (Some(4), Some(false)));
    assert_eq!(s.filter, Some((FilterKind::Gauss, Some(2.0))));
    assert_eq!(s.cutoff, Some(Color::gray(0.5)));
    assert_eq!(s.shadowtransp_toggles, 1);
}

#[test]
fn a_refused_light_is_an_error_at_its_type() {
    // The builder refuses the spot before taking the `noshadow` flag.
    let e =
        parse_text("light 1 spot 0 0 5  0 0 0  1 110 20 noshadow\nsphere 1 0 0 0\n").unwrap_err();
    let loc = e.loc.as_ref().unwrap();
    assert_eq!((loc.line, loc.col), (1, 9));
    assert!(
        e.message.contains("invalid spotlight specification"),
        "{}",
        e.message
    );
}

/// Numbers written plainly are read without tokens (`plain_numbers`):
/// the objects, warnings and errors are those of the same values read
/// through the general path (written in parentheses), whatever the
/// spelling, the signs and what stands between the numbers.
#[test]
fn plain_numbers_read_as_the_general_path_reads_them() {
    let numbers = [
        "1",
        "-2.5",
        "- 3",
        "+4",
        "-\n5",
        ".5",
        "1e3",
        "-1e-2",
        "0.00",
        "7.",
        "12345678901234567890",
    ];
    let gaps = [" ", "  ", "\t", "\n", " /* c */ ", "\n\n  "];
    let prims = [
        ("sphere", 4),
        ("triangle", 9),
        ("triangle", 18),
        ("cylinder", 7),
        ("disc", 7),
        ("box", 6),
        ("cone", 8),
    ];
    let mut x: u64 = 99;
    let mut next = |n: usize| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) as usize % n
    };
    for _ in 0..400 {
        let (mut plain, mut general) = (String::new(), String::new());
        for _ in 0..1 + next(6) {
            let (kw, n) = prims[next(prims.len())];
            // Sometimes a number short or one too many: an error there.
            let n = match next(20) {
                0 => n - 1,
                1 => n + 1,
                _ => n,
            };
            plain.push_str(kw);
            general.push_str(kw);
            if next(3) == 0 {
                plain.push_str(" diffuse 1 0 0");
                general.push_str(" diffuse 1 0 0");
            }
            for _ in 0..n {
                let gap = gaps[next(gaps.len())];
                // Degenerate objects now and then, for their warnings.
                let num = if next(8) == 0 {
                    "0"
                } else {
                    numbers[next(numbers.len())]
                };
                plain.push_str(gap);
                general.push_str(gap);
                plain.push_str(num);
                general.push_str(&format!("({num})"));
            }
            // The next keyword where it is in both texts.
            let end = ["\n", " translate 1 2 3\n", "\n/* x */"][next(3)];
            plain.push_str(end);
            general.push_str(end);
        }
        let describe = |r: PResult<Parsed>| match r {
            Ok(p) => format!(
                "{:?}\n{:?}",
                p.scene.world_children(),
                p.warnings
                    .iter()
                    .map(|w| (&w.message, w.loc.as_ref().map(|l| (l.line, l.col))))
                    .collect::<Vec<_>>()
            ),
            // The general text is longer, so only the line is the same.
            Err(e) => format!("error on line {:?}", e.loc.map(|l| l.line)),
        };
        assert_eq!(
            describe(parse_text(&plain)),
            describe(parse_text(&general)),
            "{plain}\n---\n{general}"
        );
    }
}

/// An error just after numbers read without tokens points where it is.
#[test]
fn errors_after_plain_numbers_keep_their_place() {
    let e = parse_text("sphere 1 2\n  3 4 5 oops\n").unwrap_err();
    let loc = e.loc.expect("a location");
    assert_eq!((loc.line, loc.col, loc.len), (2, 7, 1), "{}", e.message);
    assert!(e.message.contains("the number `5`"), "{}", e.message);
    let e = parse_text("triangle 1 2 3 4 5 6 7 8 -\n  -9\n").unwrap_err();
    let loc = e.loc.expect("a location");
    assert_eq!((loc.line, loc.col), (1, 26), "{}", e.message);
}
