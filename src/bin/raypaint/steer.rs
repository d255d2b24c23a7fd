//! What the mouse asks of the render, read from `/steer` requests and
//! handed to the library's `render::Steering`: a point to sample first
//! (once, or supersampled) and a rectangle to which refinement is
//! restricted.
//!
//! The page POSTs one request at a time:
//! `{"focus":[x,y],"mode":"single"|"super"}`, `{"focus":null}`,
//! `{"region":[x0,y0,x1,y1]}` or `{"region":null}`, in pixels of the frame
//! (x to the right, y down from the top row; the region's corners are
//! both inside it, in any order).

use rayshade::render::{Focus, FocusMode, Rect, Steering};
use serde_json::Value;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    Focus(Option<Focus>),
    Region(Option<Rect>),
}

pub fn apply(steering: &Steering, r: Request) {
    match r {
        Request::Focus(f) => steering.set_focus(f),
        Request::Region(r) => steering.set_region(r),
    }
}

/// Reads a request's body.
pub fn parse(body: &str) -> Result<Request, String> {
    let v: Value = serde_json::from_str(body).map_err(|e| format!("not JSON: {e}"))?;
    let coords = |v: &Value, n: usize| -> Result<Vec<usize>, String> {
        let a = v
            .as_array()
            .filter(|a| a.len() == n)
            .ok_or_else(|| format!("expected {n} numbers"))?;
        a.iter()
            .map(|x| {
                x.as_f64()
                    .filter(|f| f.is_finite() && *f >= 0.0 && *f < 1e9)
                    .map(|f| f as usize)
                    .ok_or_else(|| "expected numbers of 0 or more".to_string())
            })
            .collect()
    };
    if let Some(f) = v.get("focus") {
        if f.is_null() {
            return Ok(Request::Focus(None));
        }
        let c = coords(f, 2)?;
        let mode = match v.get("mode").and_then(Value::as_str) {
            None | Some("single") => FocusMode::Single,
            Some("super") => FocusMode::Super,
            Some(m) => return Err(format!("unknown mode `{m}` (single, super)")),
        };
        return Ok(Request::Focus(Some(Focus {
            x: c[0],
            y: c[1],
            mode,
        })));
    }
    if let Some(r) = v.get("region") {
        if r.is_null() {
            return Ok(Request::Region(None));
        }
        let c = coords(r, 4)?;
        return Ok(Request::Region(Some(Rect {
            x0: c[0].min(c[2]),
            y0: c[1].min(c[3]),
            // The library's rectangle ends before x1, y1.
            x1: c[0].max(c[2]) + 1,
            y1: c[1].max(c[3]) + 1,
        })));
    }
    Err("expected \"focus\" or \"region\"".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_read() {
        assert_eq!(
            parse(r#"{"focus":[3,4],"mode":"super"}"#).unwrap(),
            Request::Focus(Some(Focus {
                x: 3,
                y: 4,
                mode: FocusMode::Super
            }))
        );
        assert_eq!(
            parse(r#"{"focus":[3,4]}"#).unwrap(),
            Request::Focus(Some(Focus {
                x: 3,
                y: 4,
                mode: FocusMode::Single
            }))
        );
        assert_eq!(
            parse(r#"{"region":[9,8,1,2]}"#).unwrap(),
            Request::Region(Some(Rect {
                x0: 1,
                y0: 2,
                x1: 10,
                y1: 9
            }))
        );
        assert_eq!(parse(r#"{"focus":null}"#).unwrap(), Request::Focus(None));
        assert_eq!(parse(r#"{"region":null}"#).unwrap(), Request::Region(None));
    }

    #[test]
    fn bad_requests_say_why() {
        assert!(parse("nope").is_err());
        assert!(parse(r#"{"focus":[1]}"#).is_err());
        assert!(parse(r#"{"focus":[1,-2]}"#).is_err());
        assert!(parse(r#"{"focus":[1,2],"mode":"x"}"#).is_err());
        assert!(parse(r#"{}"#).is_err());
    }
}
