//! The NFF converter on any bytes, then the parser on the text it wrote,
//! with positions taken back to the NFF (as `rayshade x.nff` loads it):
//! a scene or a diagnostic, never a panic. The text written must be
//! rayshade's language: the parser may refuse a value in it (a cone too
//! thin to invert), never its syntax.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rayshade::Diagnostic;
use rayshade::cancel::Cancel;
use rayshade::convert::nff;
use rayshade::lang::cpp::decode_lossy;
use rayshade::lang::parser::{ParseOptions, parse};

fuzz_target!(|data: &[u8]| {
    let (text, _warning) = decode_lossy("fuzz.nff", data);
    let converted = match nff::convert("fuzz.nff", &text, &Cancel::default()) {
        Ok(c) => c,
        Err(e) => {
            // Rendering the diagnostic (caret line included) must not panic.
            let _ = Diagnostic::from(e).to_string();
            return;
        }
    };
    for w in &converted.warnings {
        let _ = w.to_string();
    }
    let map = converted.source_map("fuzz.nff", &text);
    match parse(&converted.text, &map, &ParseOptions::default()) {
        Ok(parsed) => {
            for w in &parsed.warnings {
                let _ = w.to_string();
            }
        }
        Err(d) => {
            let m = &d.message;
            assert!(
                !(m.starts_with("expected")
                    || m.contains("unexpected")
                    || m.contains("cannot start")),
                "the converter wrote text rayshade cannot read: {d}\n{}",
                converted.text
            );
            let _ = d.to_string();
        }
    }
});
