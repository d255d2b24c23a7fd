//! What the mouse asks of the render: a point to sample first (once, or
//! supersampled) and a rectangle to which refinement is restricted.
//!
//! The page POSTs one request at a time to `/steer`:
//! `{"focus":[x,y],"mode":"single"|"super"}`, `{"focus":null}`,
//! `{"region":[x0,y0,x1,y1]}` or `{"region":null}`, in pixels of the frame
//! (x to the right, y down from the top row, the region's corners
//! inclusive). Until the renderer takes steering, the requests are only
//! kept here (`Steering::apply` is the one place that will hand them on).

use std::sync::Mutex;

use serde_json::Value;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Single-sample the pixels under the cursor first.
    Single,
    /// Supersample them.
    Super,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Focus {
    pub x: usize,
    pub y: usize,
    pub mode: Mode,
}

/// Pixels `x0..=x1` by `y0..=y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    Focus(Option<Focus>),
    Region(Option<Rect>),
}

/// The steering asked for so far.
#[derive(Default)]
pub struct Steering {
    state: Mutex<(Option<Focus>, Option<Rect>)>,
}

impl Steering {
    pub fn apply(&self, r: Request) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        match r {
            Request::Focus(f) => s.0 = f,
            Request::Region(r) => s.1 = r,
        }
    }

    #[cfg(test)]
    pub fn get(&self) -> (Option<Focus>, Option<Rect>) {
        *self.state.lock().unwrap()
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
            None | Some("single") => Mode::Single,
            Some("super") => Mode::Super,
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
            x1: c[0].max(c[2]),
            y1: c[1].max(c[3]),
        })));
    }
    Err("expected \"focus\" or \"region\"".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_read_and_kept() {
        let s = Steering::default();
        s.apply(parse(r#"{"focus":[3,4],"mode":"super"}"#).unwrap());
        s.apply(parse(r#"{"region":[9,8,1,2]}"#).unwrap());
        let (f, r) = s.get();
        assert_eq!(
            f,
            Some(Focus {
                x: 3,
                y: 4,
                mode: Mode::Super
            })
        );
        assert_eq!(
            r,
            Some(Rect {
                x0: 1,
                y0: 2,
                x1: 9,
                y1: 8
            })
        );
        s.apply(parse(r#"{"focus":null}"#).unwrap());
        s.apply(parse(r#"{"region":null}"#).unwrap());
        assert_eq!(s.get(), (None, None));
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
