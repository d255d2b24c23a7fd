//! The light types as the scene language writes them, each described once
//! (as primitives and textures are): `light INTENSITY TYPE ...`.

use super::{Light, LightError};
use crate::math::Color;
use crate::model::syntax::{Args, Param};

/// What a `light` statement makes.
#[derive(Debug)]
pub enum Made {
    /// The ambient light of the scene (`light I ambient`).
    Ambient(Color),
    /// Light sources: one, or the cells of an area light.
    Lights(Vec<Light>),
}

/// A light type: the parser reads `params` after `keyword` and hands their
/// values, with the intensity written before the keyword, to `build`.
pub struct Syntax {
    pub keyword: &'static str,
    pub params: &'static [Param],
    pub build: fn(&mut Args, Color) -> Result<Made, LightError>,
}

/// Every light type.
pub const SYNTAX: &[&Syntax] = &[&AMBIENT, &POINT, &DIRECTIONAL, &EXTENDED, &SPOT, &AREA];

/// Most cells an area light may have.
const MAX_AREA_CELLS: i64 = 1 << 20;

const NOSHADOW: Param = Param::Flag("noshadow");

/// One light, casting shadows unless `noshadow` followed.
fn one(mut light: Light, a: &mut Args) -> Result<Made, LightError> {
    light.shadow = !a.flag();
    Ok(Made::Lights(vec![light]))
}

const AMBIENT: Syntax = Syntax {
    keyword: "ambient",
    params: &[],
    build: |_, color| Ok(Made::Ambient(color)),
};

const POINT: Syntax = Syntax {
    keyword: "point",
    params: &[Param::Vector("the position"), NOSHADOW],
    build: |a, color| one(Light::point(color, a.vector()), a),
};

const DIRECTIONAL: Syntax = Syntax {
    keyword: "directional",
    params: &[Param::Vector("the direction"), NOSHADOW],
    build: |a, color| one(Light::directional(color, a.vector())?, a),
};

const EXTENDED: Syntax = Syntax {
    keyword: "extended",
    params: &[
        Param::Number("the radius"),
        Param::Vector("the position"),
        NOSHADOW,
    ],
    build: |a, color| one(Light::extended(color, a.number(), a.vector()), a),
};

/// `spot FROM TO COEF [INNER OUTER]`, angles in degrees.
const SPOT: Syntax = Syntax {
    keyword: "spot",
    params: &[
        Param::Vector("the position"),
        Param::Vector("the point aimed at"),
        Param::Number("the falloff"),
        Param::Optional(&[
            Param::Number("the inner angle"),
            Param::Number("the outer angle"),
        ]),
        NOSHADOW,
    ],
    build: |a, color| {
        let (from, to, coef) = (a.vector(), a.vector(), a.number());
        let (inner, outer) = match a.count() {
            0 => (0.0, 0.0),
            _ => (a.number(), a.number()),
        };
        one(Light::spot(color, from, to, coef, inner, outer)?, a)
    },
};

/// `area CORNER U_END U_SAMPLES V_END V_SAMPLES [noshadow]`.
const AREA: Syntax = Syntax {
    keyword: "area",
    params: &[
        Param::Vector("the corner"),
        Param::Vector("the end of the first edge"),
        Param::Whole("the samples along the first edge"),
        Param::Vector("the end of the second edge"),
        Param::Whole("the samples along the second edge"),
        NOSHADOW,
    ],
    build: |a, color| {
        let (corner, u, usamp, v, vsamp) =
            (a.vector(), a.vector(), a.whole(), a.vector(), a.whole());
        let shadow = !a.flag();
        if (usamp as i64) * (vsamp as i64) > MAX_AREA_CELLS {
            return Err(LightError(format!(
                "area light with {usamp} x {vsamp} samples is too many (at most {MAX_AREA_CELLS} in all)"
            )));
        }
        Light::area(color, corner, u, usamp, v, vsamp, shadow).map(Made::Lights)
    },
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;
    use crate::model::syntax::Value;

    fn build(keyword: &str, values: Vec<Value>) -> Result<Made, LightError> {
        let s = SYNTAX.iter().find(|s| s.keyword == keyword).unwrap();
        let mut a = Args::default();
        for v in values {
            a.push(v);
        }
        let made = (s.build)(&mut a, Color::WHITE);
        assert!(a.all_taken());
        made
    }

    #[test]
    fn noshadow_and_area_cells() {
        let Ok(Made::Lights(l)) = build(
            "point",
            vec![Value::Vector(vec3(1.0, 2.0, 3.0)), Value::Count(1)],
        ) else {
            panic!("a light")
        };
        assert!(!l[0].shadow);
        let area = |n| {
            build(
                "area",
                vec![
                    Value::Vector(vec3(0.0, 0.0, 0.0)),
                    Value::Vector(vec3(1.0, 0.0, 0.0)),
                    Value::Whole(n),
                    Value::Vector(vec3(0.0, 1.0, 0.0)),
                    Value::Whole(n),
                    Value::Count(0),
                ],
            )
        };
        let Ok(Made::Lights(cells)) = area(3) else {
            panic!("cells")
        };
        assert!(cells.len() == 9 && cells.iter().all(|c| c.shadow));
        let e = area(2000).unwrap_err();
        assert!(e.0.contains("2000 x 2000 samples is too many"), "{}", e.0);
    }
}
