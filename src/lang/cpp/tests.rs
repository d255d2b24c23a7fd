//! Tests of the preprocessor. Expected outputs are what C's rules (and
//! GCC's cpp, checked by hand) give for each input.

use std::path::{Path, PathBuf};

use super::*;
use crate::lang::diag::Severity;

fn run(text: &str) -> Result<(Preprocessed, Vec<Diagnostic>), Diagnostic> {
    preprocess("t.ray", text, &CppOptions::default())
}

/// Output text of a successful run.
fn pp(text: &str) -> String {
    match run(text) {
        Ok((p, _)) => p.text,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

/// The error of a failing run.
fn fails(text: &str) -> Diagnostic {
    match run(text) {
        Ok((p, _)) => panic!("expected an error, got output:\n{}", p.text),
        Err(e) => e,
    }
}

fn warnings(text: &str) -> Vec<Diagnostic> {
    run(text).map(|(_, w)| w).unwrap_or_else(|e| panic!("{e}"))
}

/// Non-blank output, whitespace runs squeezed, lines joined with " | ".
fn squeeze(s: &str) -> String {
    s.lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" | ")
}

/// A fresh temporary folder for include tests.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rayshade-cpp-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

fn run_file(path: &Path, opts: &CppOptions) -> Result<(Preprocessed, Vec<Diagnostic>), Diagnostic> {
    let text = std::fs::read_to_string(path).unwrap();
    preprocess(&path.to_string_lossy(), &text, opts)
}

// ---- lines, columns, comments ----

#[test]
fn plain_text_is_unchanged_line_for_line() {
    let src = "eyep 0 -8 4\n\tlookp 0 0 .5\n\nplane 0 0 0\n";
    assert_eq!(pp(src), src);
}

#[test]
fn comments_become_spaces_and_keep_lines() {
    let out = pp("a /* x */ b\n/* one\n two\n*/ c // tail\nd");
    // Columns of b and c stay where they were; trailing blanks are dropped.
    assert_eq!(out, "a         b\n\n\n   c\nd\n");
}

#[test]
fn no_comments_or_macros_inside_literals() {
    let out = pp("#define X 1\n\"X /* no */\" 'X' X\n");
    assert_eq!(out, "\n\"X /* no */\" 'X' 1\n");
}

#[test]
fn crlf_line_ends_are_read() {
    assert_eq!(pp("#define A 7\r\nA\r\n"), "\n7\n");
}

#[test]
fn directive_lines_become_empty_lines() {
    let (p, _) = run("#define A 1\n#undef A\nsphere\n").unwrap();
    assert_eq!(p.text, "\n\nsphere\n");
    assert_eq!(p.origin(3), ("t.ray".into(), 3));
}

#[test]
fn backslash_continuation() {
    // The define spans two physical lines; text after it keeps its line.
    let (p, _) = run("#define TWO 1 \\\n  2\nTWO\nx\n").unwrap();
    assert_eq!(squeeze(&p.text), "1 2 | x");
    assert_eq!(p.text.lines().nth(2), Some("1 2"));
    assert_eq!(p.origin(4), ("t.ray".into(), 4));
    // A splice in the middle of a word joins it.
    assert_eq!(squeeze(&pp("ab\\\ncd\n")), "abcd");
}

#[test]
fn directive_may_follow_a_multiline_comment() {
    // As with GCC: the comment is whitespace, so `#` starts the line.
    assert_eq!(squeeze(&pp("/* a\n */ #define X 1\nX\n")), "1");
    // A comment with a newline inside a directive does not end it.
    assert_eq!(squeeze(&pp("#define Y 1 /* c\n */ 2\nY\n")), "1 2");
}

#[test]
fn shorter_expansion_keeps_later_columns() {
    let out = pp("#define LONGNAME 2.\nfoo LONGNAME  bar\nLONGNAME.map\n#define D maps\nD.map\n");
    let lines: Vec<&str> = out.lines().collect();
    // `bar` stays in column 15 where it was.
    assert_eq!(lines[1].find("bar"), Some(14));
    assert!(lines[1].starts_with("foo 2."));
    // No whitespace was before `.map`, so none is added unless the two
    // would glue into one C token (`2..map` would be one number; GCC too
    // writes `2. .map`).
    assert_eq!(lines[2], "2. .map");
    assert_eq!(lines[4], "maps.map");
}

#[test]
fn location_maps_line_and_keeps_column() {
    let (p, _) = run("#define A 1\n  sphere A\n").unwrap();
    let loc = p.location(2, 3, 6);
    assert_eq!((&*loc.file, loc.line, loc.col, loc.len), ("t.ray", 2, 3, 6));
    assert_eq!(loc.text.as_deref(), Some("  sphere A"));
    assert_eq!(p.source_line(1).as_deref(), Some("#define A 1"));
}

#[test]
fn identity_maps_one_to_one() {
    let p = Preprocessed::identity("s.ray", "a\n#define X\nb\n".into());
    assert_eq!(p.text, "a\n#define X\nb\n");
    assert_eq!(p.origin(3), ("s.ray".into(), 3));
    assert_eq!(p.source_line(2).as_deref(), Some("#define X"));
}

// ---- macros ----

#[test]
fn object_like_macros_rescan() {
    assert_eq!(
        squeeze(&pp("#define A B C\n#define B 1\n#define C 2\nA\n")),
        "1 2"
    );
}

#[test]
fn function_like_macros() {
    let src = "#define BALL(s,x,y) sphere s .5 x y .5\nBALL(shiny, -1, 0)\nBALL((a,b), f(1,2), )\n";
    assert_eq!(
        squeeze(&pp(src)),
        "sphere shiny .5 -1 0 .5 | sphere (a,b) .5 f(1,2) .5"
    );
    // A function-like name without `(` is left alone.
    assert_eq!(squeeze(&pp("#define F(x) x\nF + F\n")), "F + F");
}

#[test]
fn arguments_across_lines() {
    let (p, _) = run("#define P(a,b) a+b\nP(1,\n 2)\nafter\n").unwrap();
    let lines: Vec<&str> = p.text.lines().collect();
    assert_eq!(lines[1], "1+2");
    assert_eq!(lines[2], "");
    assert_eq!(lines[3], "after");
    assert_eq!(p.origin(4), ("t.ray".into(), 4));
    // The `(` may start the next line.
    // Tokens after the `)` stay on their own line.
    assert_eq!(squeeze(&pp("#define F(x) <x>\nF\n\n(3) y\n")), "<3> | y");
}

#[test]
fn argument_count_is_checked() {
    let e = fails("#define F(a,b) a\nF(1)\n");
    assert!(
        e.message.contains("requires 2 arguments, but only 1 given"),
        "{e}"
    );
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 1)));
    let e = fails("#define F(a) a\nF(1,2)\n");
    assert!(
        e.message.contains("passed 2 arguments, but takes just 1"),
        "{e}"
    );
    let e = fails("#define F(a) a\nF(1,\n");
    assert!(e.message.contains("unterminated argument list"), "{e}");
}

#[test]
fn stringize_and_paste() {
    let src = "#define S(x) #x\n#define C(a,b) a##b\n#define C3(a,b,c) a ## b ## c\n\
               S( \"a\\n\"  b   'c' )\nC(x,y) C(1,2) C(,z) C(,) C3(p,,q)\n";
    assert_eq!(squeeze(&pp(src)), r#""\"a\\n\" b 'c'" | xy 12 z pq"#);
}

#[test]
fn bad_paste_is_a_warning() {
    let w = warnings("#define C(a,b) a##b\nC(x,.5)\n");
    assert!(
        w.iter()
            .any(|d| d.message.contains("pasting \"x\" and \".5\"")),
        "{w:?}"
    );
}

#[test]
fn no_recursive_self_expansion() {
    assert_eq!(squeeze(&pp("#define foo foo bar\nfoo\n")), "foo bar");
    assert_eq!(squeeze(&pp("#define a b\n#define b a\na b\n")), "a b");
    // The name painted inside its own expansion stays unexpanded even
    // when a `(` follows later.
    assert_eq!(squeeze(&pp("#define f(x) x f\nf(1)(2)\n")), "1 f(2)");
}

/// The C standard's example in 6.10.3.5 (EXAMPLE 3).
#[test]
fn c_standard_example_3() {
    let src = "#define x 3\n#define f(a) f(x * (a))\n#undef x\n#define x 2\n#define g f\n\
#define z z[0]\n#define h g(~\n#define m(a) a(w)\n#define w 0,1\n#define t(a) a\n\
#define p() int\n#define q(x) x\n#define r(x,y) x ## y\n#define str(x) # x\n\
f(y+1) + f(f(z)) % t(t(g)(0) + t)(1);\ng(x+(3,4)-w) | h 5) & m\n(f)^m(m);\n\
p() i[q()] = { q(1), r(2,3), r(4,), r(,5), r(,) };\nchar c[2][6] = { str(hello), str() };\n";
    let want = "f(2 * (y+1)) + f(2 * (f(2 * (z[0])))) % f(2 * (0)) + t(1);\
f(2 * (2+(3,4)-0,1)) | f(2 * (~ 5)) & f(2 * (0,1))^m(0,1);\
int i[] = { 1, 23, 4, 5, };\
char c[2][6] = { \"hello\", \"\" };";
    let strip = |s: &str| s.chars().filter(|c| !c.is_whitespace()).collect::<String>();
    assert_eq!(strip(&pp(src)), strip(want));
}

/// The C standard's example in 6.10.3.5 (EXAMPLE 4, without the include).
#[test]
fn c_standard_example_4() {
    let src = r#"#define str(s) # s
#define xstr(s) str(s)
#define debug(s, t) printf("x" # s "= %d, x" # t "= %s", \
 x ## s, x ## t)
#define glue(a, b) a ## b
#define xglue(a, b) glue(a, b)
#define HIGHLOW "hello"
#define LOW LOW ", world"
debug(1, 2);
fputs(str(strncmp("abc\0d", "abc", '\4') // this goes away
 == 0) str(: @\n), s);
glue(HIGH, LOW);
xglue(HIGH, LOW)
"#;
    let want = r#"printf("x" "1" "= %d, x" "2" "= %s", x1, x2); | fputs("strncmp(\"abc\\0d\", \"abc\", '\\4') == 0" | ": @\n", s); | "hello"; | "hello" ", world""#;
    assert_eq!(squeeze(&pp(src)), want);
}

#[test]
fn variadic_macros() {
    let src =
        "#define V(f, ...) f(__VA_ARGS__)\n#define N(args...) [args]\nV(g, 1, 2) V(h) N(a, b)\n";
    assert_eq!(squeeze(&pp(src)), "g(1, 2) h() [a, b]");
}

#[test]
fn redefinition_warns_only_when_different() {
    assert!(warnings("#define A 1\n#define A 1\n").is_empty());
    let w = warnings("#define A 1\n#define A 2\nA\n");
    assert_eq!(w.len(), 1);
    assert!(w[0].message.contains("\"A\" redefined"));
    assert_eq!(w[0].loc.as_ref().map(|l| l.line), Some(2));
}

#[test]
fn define_errors() {
    assert!(fails("#define\n").message.contains("no macro name"));
    assert!(fails("#define 3 x\n").message.contains("identifiers"));
    assert!(fails("#define defined 1\n").message.contains("defined"));
    assert!(
        fails("#define F(x) #y\n")
            .message
            .contains("'#' is not followed")
    );
    assert!(fails("#define F(x) ## x\n").message.contains("either end"));
    assert!(fails("#define F(x,x) x\n").message.contains("duplicate"));
    assert!(fails("#define F(x x\n").message.contains("parameter list"));
}

#[test]
fn undef_removes() {
    assert_eq!(squeeze(&pp("#define A 1\n#undef A\nA\n")), "A");
    assert!(fails("#undef\n").message.contains("no macro name"));
}

#[test]
fn file_and_line() {
    assert_eq!(squeeze(&pp("a\n__LINE__ __FILE__\n")), "a | 2 \"t.ray\"");
    assert_eq!(squeeze(&pp("#define L __LINE__\n\nL\n")), "3");
}

#[test]
fn command_line_options() {
    let opts = parse_cpp_args("-DA -D B=2 -D'F(x)=x+1' -UC -I inc -Iother").unwrap();
    assert_eq!(
        opts.defines,
        vec![
            ("A".into(), "1".into()),
            ("B".into(), "2".into()),
            ("F(x)".into(), "x+1".into())
        ]
    );
    assert_eq!(opts.undefines, vec!["C".to_string()]);
    assert_eq!(
        opts.include_dirs,
        vec![PathBuf::from("inc"), PathBuf::from("other")]
    );
    let (p, _) = preprocess("t.ray", "A B F(3)\n", &opts).unwrap();
    assert_eq!(squeeze(&p.text), "1 2 3+1");
    let e = parse_cpp_args("-traditional").unwrap_err();
    assert!(matches!(&e, CppArgsError::Unsupported { option } if option == "-traditional"));
    assert_eq!(
        e.to_string(),
        "unsupported preprocessor option `-traditional` (only -D, -U and -I are understood)"
    );
    let e = parse_cpp_args("-D").unwrap_err();
    assert!(matches!(&e, CppArgsError::MissingArgument { option } if option == "-D"));
    assert_eq!(e.to_string(), "option -D needs an argument");
    let e = parse_cpp_args("-D=3").unwrap_err();
    assert!(matches!(&e, CppArgsError::NoMacroName { arg } if arg == "=3"));
    assert_eq!(e.to_string(), "option -D=3: no macro name given");
    let e = parse_cpp_args("-D'A=1").unwrap_err();
    assert!(matches!(
        e,
        CppArgsError::UnmatchedQuote { quote: '\'', .. }
    ));
    assert_eq!(e.to_string(), "unmatched ' in \"-D'A=1\"");
    let mut opts = CppOptions::default();
    opts.defines.push(("X".into(), "1".into()));
    opts.undefines.push("X".into());
    let (p, _) = preprocess("t.ray", "#ifdef X\nyes\n#endif\n", &opts).unwrap();
    assert_eq!(squeeze(&p.text), "");
}

// ---- conditionals ----

fn truth(expr: &str) -> bool {
    let out = pp(&format!("#if {expr}\nyes\n#else\nno\n#endif\n"));
    match squeeze(&out).as_str() {
        "yes" => true,
        "no" => false,
        o => panic!("{o}"),
    }
}

#[test]
fn if_arithmetic() {
    // Each expected value worked out with C's rules.
    let cases: &[(&str, bool)] = &[
        ("1 + 2 * 3 == 7", true),
        ("(1 + 2) * 3 == 9", true),
        ("10 - 4 - 3 == 3", true),
        ("-1 < 0", true),
        ("-1 < 0u", false), // -1 converts to UINTMAX_MAX
        ("0x10 == 16 && 010 == 8 && 0b101 == 5", true),
        (
            "'a' == 97 && '\\n' == 10 && '\\x41' == 65 && '\\101' == 65",
            true,
        ),
        ("'\\377' < 0", true),   // plain char is signed
        ("'ab' == 24930", true), // 'a'*256 + 'b'
        ("~0 == -1 && !0 == 1 && !5 == 0", true),
        ("1 << 4 == 16 && -16 >> 2 == -4", true),
        ("5 % 3 == 2 && -5 / 2 == -2 && -5 % 2 == -1", true),
        ("(7 & 3) == 3 && (4 | 1) == 5 && (6 ^ 3) == 5", true),
        ("1 ? 2 : 0", true),
        ("0 ? 1 : 0", false),
        ("0 ? 1/0 : 3", true),
        ("0 && 1/0", false),
        ("1 || 1/0", true),
        ("UNDEFINED_NAME", false),
        ("UNDEFINED_NAME == 0", true),
        ("18446744073709551615 == -1", true),
        ("0xFFFFFFFFFFFFFFFF > 0", true),
        ("2 > 1 > 0", true),
        ("3 >= 3 && 3 <= 3 && 3 != 4", true),
        ("(1, 0)", false),
        ("10L == 10 && 10ul == 10u", true),
        ("1 ? 0 : 1 ? 1 : 1", false),
    ];
    for &(e, want) in cases {
        assert_eq!(truth(e), want, "#if {e}");
    }
}

#[test]
fn if_with_macros_and_defined() {
    let src = "#define LEVEL 2\n#define TWICE(x) ((x)*2)\n\
               #if TWICE(LEVEL) == 4 && defined LEVEL && defined(TWICE) && !defined NOPE\nyes\n#endif\n";
    assert_eq!(squeeze(&pp(src)), "yes");
    // `defined` produced by a macro works too.
    assert_eq!(
        squeeze(&pp("#define D defined(X)\n#define X\n#if D\nyes\n#endif\n")),
        "yes"
    );
}

#[test]
fn if_errors() {
    let cases: &[(&str, &str)] = &[
        ("1/0", "division by zero"),
        ("", "with no expression"),
        ("1 +", "no right operand"),
        ("1.5", "floating constant"),
        ("(1", "missing ')'"),
        ("1 2", "missing binary operator"),
        ("\"s\"", "not valid"),
        ("1 ? 2", "without following ':'"),
        ("defined", "requires an identifier"),
        ("defined(X", "missing ')' after \"defined\""),
        ("08", "invalid digit"),
        ("1zz", "invalid suffix"),
        ("99999999999999999999", "too large"),
        ("x = 1", "not valid"),
    ];
    for &(e, msg) in cases {
        let err = fails(&format!("\n#if {e}\n#endif\n"));
        assert!(err.message.contains(msg), "#if {e}: {err}");
        assert_eq!(err.loc.as_ref().map(|l| l.line), Some(2), "#if {e}");
    }
}

#[test]
fn deep_expression_is_an_error_not_a_crash() {
    let e = fails(&format!("#if {}1\n#endif\n", "(".repeat(100_000)));
    assert!(e.message.contains("nested too deeply"), "{e}");
    let e = fails(&format!("#if {}1\n#endif\n", "~".repeat(100_000)));
    assert!(e.message.contains("nested too deeply"), "{e}");
}

#[test]
fn ifdef_ifndef_elif_else() {
    let src = "#define A\n#ifdef A\na\n#else\nnot a\n#endif\n#ifndef A\nnot a\n#endif\n\
               #if 0\nzero\n#elif 1\none\n#elif 1\nlater\n#else\nelse\n#endif\n\
               #if 0\n#if 1\nskipped\n#else\nskipped too\n#endif\n#elif 0\n#else\nouter else\n#endif\n";
    assert_eq!(squeeze(&pp(src)), "a | one | outer else");
}

#[test]
fn skipped_text_is_not_interpreted() {
    // Unknown directives, bad expressions and unterminated literals in a
    // skipped group are fine.
    let src = "#if 0\n#foo bar\n#if 1/0\n#endif\nit's\n#endif\nok\n";
    assert_eq!(squeeze(&pp(src)), "ok");
    // Nor is an #elif after a taken branch evaluated.
    assert_eq!(squeeze(&pp("#if 1\nok\n#elif 1/0\n#endif\n")), "ok");
}

#[test]
fn conditional_structure_errors() {
    let e = fails("a\n#if 1\nb\n");
    assert!(e.message.contains("unterminated #if"), "{e}");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 1)));
    assert!(fails("#endif\n").message.contains("#endif without #if"));
    assert!(fails("#else\n").message.contains("#else without #if"));
    assert!(fails("#elif 1\n").message.contains("#elif without #if"));
    assert!(
        fails("#if 1\n#else\n#else\n#endif\n")
            .message
            .contains("#else after #else")
    );
    assert!(
        fails("#if 1\n#else\n#elif 1\n#endif\n")
            .message
            .contains("#elif after #else")
    );
    let e = fails("#ifdef\n#endif\n");
    assert!(e.message.contains("no macro name given in #ifdef"), "{e}");
}

#[test]
fn extra_tokens_warn() {
    let w = warnings("#ifdef A B\n#endif C\n");
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w.iter().all(|d| d.message.contains("extra tokens")));
}

// ---- other directives ----

#[test]
fn error_and_warning() {
    let e = fails("a\n  #error no good: x\n");
    assert_eq!(e.message, "#error no good: x");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 3)));
    let w = warnings("#warning careful\n");
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].severity, Severity::Warning);
    assert_eq!(w[0].message, "#warning careful");
    // #error in a skipped group does nothing.
    assert_eq!(squeeze(&pp("#if 0\n#error no\n#endif\n")), "");
}

#[test]
fn pragma_null_and_unknown() {
    assert_eq!(squeeze(&pp("#pragma whatever\n#\n# \nx\n")), "x");
    let e = fails("#frobnicate\n");
    assert!(
        e.message
            .contains("invalid preprocessing directive #frobnicate")
    );
}

#[test]
fn line_directives_move_locations() {
    let src = "a\n#line 100 \"other.ray\"\nb\n__LINE__ __FILE__\n# 7 \"x.h\" 1 3\nc\n#line 20\nd\n";
    let (p, _) = run(src).unwrap();
    let line_of = |word: &str| {
        let n = p
            .text
            .lines()
            .position(|l| l.trim_start().starts_with(word))
            .unwrap()
            + 1;
        p.origin(n as u32)
    };
    assert_eq!(line_of("a"), ("t.ray".into(), 1));
    assert_eq!(line_of("b"), ("other.ray".into(), 100));
    assert_eq!(line_of("101"), ("other.ray".into(), 101));
    assert!(squeeze(&p.text).contains("101 \"other.ray\""));
    assert_eq!(line_of("c"), ("x.h".into(), 7));
    assert_eq!(line_of("d"), ("x.h".into(), 20));
    // The caret text is still the line that was read.
    assert_eq!(p.source_line(3).as_deref(), Some("b"));
    assert!(
        fails("#line x\n")
            .message
            .contains("not a positive integer")
    );
}

// ---- includes ----

#[test]
fn nested_includes_map_lines() {
    let d = temp_dir("nested");
    write(&d, "inner.h", "inner1\ninner2\n");
    write(&d, "sub/mid.h", "mid1\n#include \"../inner.h\"\nmid3\n");
    let main = write(&d, "main.ray", "top1\n#include \"sub/mid.h\"\ntop3\n");
    let (p, _) = run_file(&main, &CppOptions::default()).unwrap();
    assert_eq!(
        squeeze(&p.text),
        "top1 | mid1 | inner1 | inner2 | mid3 | top3"
    );
    let find = |w: &str| {
        let n = p.text.lines().position(|l| l == w).unwrap() as u32 + 1;
        let (f, l) = p.origin(n);
        let f = Path::new(&*f)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        (f, l, p.source_line(n).unwrap().to_string())
    };
    assert_eq!(find("top1"), ("main.ray".into(), 1, "top1".into()));
    assert_eq!(find("mid1"), ("mid.h".into(), 1, "mid1".into()));
    assert_eq!(find("inner2"), ("inner.h".into(), 2, "inner2".into()));
    assert_eq!(find("mid3"), ("mid.h".into(), 3, "mid3".into()));
    assert_eq!(find("top3"), ("main.ray".into(), 3, "top3".into()));
}

#[test]
fn error_in_included_file_names_it() {
    let d = temp_dir("errinc");
    write(&d, "bad.h", "ok\n\n#error broken here\n");
    let main = write(&d, "main.ray", "#include \"bad.h\"\n");
    let e = run_file(&main, &CppOptions::default()).unwrap_err();
    let loc = e.loc.unwrap();
    assert!(loc.file.ends_with("bad.h"), "{}", loc.file);
    assert_eq!(loc.line, 3);
    assert_eq!(loc.text.as_deref(), Some("#error broken here"));
    // Macro errors inside an include point there too.
    write(&d, "mac.h", "#define F(a) a\n\nF(1,2)\n");
    let main = write(&d, "main2.ray", "x\n#include \"mac.h\"\n");
    let e = run_file(&main, &CppOptions::default()).unwrap_err();
    let loc = e.loc.unwrap();
    assert!(loc.file.ends_with("mac.h"));
    assert_eq!(loc.line, 3);
}

#[test]
fn include_search_order() {
    let d = temp_dir("search");
    write(&d, "here/x.h", "from here\n");
    write(&d, "inc1/x.h", "from inc1\n");
    write(&d, "inc1/y.h", "y from inc1\n");
    write(&d, "inc2/y.h", "y from inc2\n");
    let main = write(
        &d,
        "here/main.ray",
        "#include \"x.h\"\n#include <x.h>\n#include \"y.h\"\n",
    );
    let opts = CppOptions {
        include_dirs: vec![d.join("inc1"), d.join("inc2")],
        ..Default::default()
    };
    let (p, _) = run_file(&main, &opts).unwrap();
    assert_eq!(squeeze(&p.text), "from here | from inc1 | y from inc1");
}

#[test]
fn missing_include_names_file_and_folders() {
    let d = temp_dir("missing");
    let main = write(&d, "main.ray", "a\n#include \"nothere.h\"\n");
    let opts = CppOptions {
        include_dirs: vec![PathBuf::from("/no/such/dir")],
        ..Default::default()
    };
    let e = run_file(&main, &opts).unwrap_err();
    assert!(e.message.contains("\"nothere.h\""), "{e}");
    assert!(e.message.contains(&*d.to_string_lossy()), "{e}");
    assert!(e.message.contains("/no/such/dir"), "{e}");
    let loc = e.loc.unwrap();
    assert_eq!(loc.line, 2);
    assert_eq!(loc.text.as_deref(), Some("#include \"nothere.h\""));
    // <...> does not look in the file's own folder.
    write(&d, "local.h", "x\n");
    let main = write(&d, "main2.ray", "#include <local.h>\n");
    let e = run_file(&main, &CppOptions::default()).unwrap_err();
    assert!(e.message.contains("local.h"), "{e}");
}

#[test]
fn an_include_bomb_is_stopped_by_the_inclusion_limit() {
    // Each file includes the next twice: 2^30 inclusions, each file's text
    // kept once.
    let d = temp_dir("bomb");
    for i in 0..30 {
        let n = i + 1;
        write(
            &d,
            &format!("f{i}.h"),
            &format!("#include \"f{n}.h\"\n#include \"f{n}.h\"\n"),
        );
    }
    write(&d, "f30.h", "sphere 1 0 0 0\n");
    let main = write(&d, "main.ray", "#include \"f0.h\"\n");
    let e = run_file(&main, &CppOptions::default()).unwrap_err();
    assert!(e.message.contains("more than 100000 #include"), "{e}");
}

#[test]
fn macro_calls_nested_deep_in_arguments_fail_before_expanding() {
    let n = 100_000;
    let src = format!("#define F(x) x\n{}1{}\n", "F(".repeat(n), ")".repeat(n));
    let e = fails(&src);
    assert!(e.message.contains("nested too deeply"), "{e}");
}

#[test]
fn include_cycle_hits_depth_limit() {
    let d = temp_dir("cycle");
    write(&d, "a.h", "#include \"b.h\"\n");
    write(&d, "b.h", "#include \"a.h\"\n");
    let main = write(&d, "main.ray", "#include \"a.h\"\n");
    let e = run_file(&main, &CppOptions::default()).unwrap_err();
    assert!(e.message.contains("nested too deeply"), "{e}");
    assert!(e.loc.unwrap().file.ends_with(".h"));
}

#[test]
fn include_guards_and_pragma_once() {
    let d = temp_dir("once");
    write(&d, "g.h", "#ifndef G\n#define G\nguarded\n#endif\n");
    write(&d, "o.h", "#pragma once\nonce\n");
    let main = write(
        &d,
        "main.ray",
        "#include \"g.h\"\n#include \"g.h\"\n#include \"o.h\"\n#include \"o.h\"\n",
    );
    let (p, _) = run_file(&main, &CppOptions::default()).unwrap();
    assert_eq!(squeeze(&p.text), "guarded | once");
}

#[test]
fn computed_include() {
    let d = temp_dir("computed");
    write(&d, "c.h", "computed\n");
    let main = write(&d, "main.ray", "#define H \"c.h\"\n#include H\n");
    let (p, _) = run_file(&main, &CppOptions::default()).unwrap();
    assert_eq!(squeeze(&p.text), "computed");
}

#[test]
fn non_utf8_include_is_read_lossily_with_a_warning() {
    let d = temp_dir("latin1");
    std::fs::write(d.join("l.h"), b"ok\ncaf\xe9 x\n").unwrap();
    let main = write(&d, "main.ray", "#include \"l.h\"\n");
    let (p, w) = run_file(&main, &CppOptions::default()).unwrap();
    assert!(p.text.contains("caf\u{fffd} x"));
    assert_eq!(w.len(), 1);
    let loc = w[0].loc.as_ref().unwrap();
    assert_eq!((loc.line, loc.col), (2, 4));
}

// ---- guards against hostile input ----

#[test]
fn macro_bomb_is_an_error() {
    let mut src = String::from("#define a0 x\n");
    for i in 1..=40 {
        src += &format!("#define a{i} a{} a{}\n", i - 1, i - 1);
    }
    src += "a40\n";
    let e = fails(&src);
    assert!(e.message.contains("too large"), "{e}");
    assert_eq!(e.loc.unwrap().line, 42);
}

#[test]
fn argument_bomb_is_an_error() {
    let src = format!("#define f(x) x x\n{}1{}\n", "f(".repeat(40), ")".repeat(40));
    assert!(fails(&src).message.contains("too large"));
    let src = format!(
        "#define g(x) x\n{}1{}\n",
        "g(".repeat(5000),
        ")".repeat(5000)
    );
    assert!(fails(&src).message.contains("nested too deeply"));
}

#[test]
fn growing_tokens_are_stopped() {
    // Each level doubles the pasted name, or the escapes of the string.
    let paste = format!(
        "#define P(x) x ## x\n#define Q(x) P(x)\n{}a{}\n",
        "Q(".repeat(60),
        ")".repeat(60)
    );
    assert!(fails(&paste).message.contains("too large"));
    let string = format!(
        "#define S(x) #x\n#define X(x) S(x)\n{}a{}\n",
        "X(".repeat(60),
        ")".repeat(60)
    );
    assert!(fails(&string).message.contains("too large"));
}

#[test]
fn output_growth_is_limited() {
    // Each line stays under the expansion limit but together they grow
    // past the (lowered) output limit.
    let mut e = engine::Engine::new(Vec::new());
    let base = 1 << 20;
    e.set_output_limit(base);
    let src = "#define A x x x x x x x x x x\n#define B A A A A A A A A A A\n\
               #define C B B B B B B B B B B\n#define D C C C C C C C C C C\n"
        .to_string()
        + &"D\n".repeat(200);
    let err = e
        .run_main("t.ray", PathBuf::new(), src.clone())
        .unwrap_err();
    assert!(err.message.contains("output too large"), "{err}");
    // The limit is the base plus four times the input.
    let line = err.loc.unwrap().line as usize;
    assert!(
        (base + 4 * src.len()) / 20_000 <= line - 4
            && line - 4 <= (base + 4 * src.len()) / 20_000 + 1,
        "{line}"
    );
}

#[test]
fn unterminated_comment_points_at_its_start() {
    let e = fails("a\n  b /* never\nclosed\n");
    assert_eq!(e.message, "unterminated comment");
    let loc = e.loc.unwrap();
    assert_eq!((loc.line, loc.col), (2, 5));
    assert_eq!(loc.text.as_deref(), Some("  b /* never"));
}

#[test]
fn unterminated_literal_warns() {
    let w = warnings("it's\n");
    assert_eq!(w.len(), 1);
    assert!(w[0].message.contains("missing terminating ' character"));
}

#[test]
fn random_bytes_do_not_panic() {
    let mut r = crate::random::Drand48::new(7);
    let pieces = [
        "#", "define", "if", "elif", "endif", "include", "(", ")", ",", "##", "\"", "'", "/*",
        "*/", "//", "\\", "\n", " ", "x", "f", "1", "defined", "line", "<", ">", "...", "?", ":",
        "__LINE__", "\u{fffd}", "\0", "é",
    ];
    for round in 0..300 {
        let text: String = if round % 2 == 0 {
            let bytes: Vec<u8> = (0..200).map(|_| (r.next_f64() * 256.0) as u8).collect();
            String::from_utf8_lossy(&bytes).into_owned()
        } else {
            (0..80)
                .map(|_| pieces[(r.next_f64() * pieces.len() as f64) as usize])
                .collect()
        };
        // Either result is fine; it must simply return.
        let _ = run(&text);
        let _ = parse_cpp_args(&text);
        let p = external::from_marked("r", &text, &mut |_| Some(text.as_bytes().to_vec()));
        for l in 0..=p.line_count() + 1 {
            let _ = p.location(l, 1, 1);
        }
        let _ = run(&format!("#define f(x) x f(x) #x\n#define x f\n{text}"));
    }
}

// ---- real scenes ----

fn scenes() -> Option<PathBuf> {
    crate::corpus::find("conformance_scenes_preprocess", "scenes")
}

/// The project's own scene for the preprocessor (an include, macros with
/// arguments, conditionals).
fn own_cpp_scene() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/features/cpp.ray")
}

#[test]
fn conformance_scenes_preprocess() {
    let Some(d) = scenes() else {
        return;
    };
    for f in [
        "features/cpp.ray",
        "examples/planet.ray",
        "examples/glass.ray",
    ] {
        let (p, w) = run_file(&d.join(f), &CppOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(w.is_empty(), "{f}: {w:?}");
        assert!(!p.text.contains('#'), "{f}");
    }
    let (p, _) = run_file(&d.join("features/cpp.ray"), &CppOptions::default()).unwrap();
    // LEVEL is 2 from cppdefs.h, then undefined: one big ball is skipped,
    // the LEVEL > 1 ball and the #ifndef ball are kept.
    let s = squeeze(&p.text);
    assert!(s.contains("sphere shiny .5 -1 0 .5 | sphere matte .5 1 0 .5 | sphere matte .5 0 1.5 .5 | sphere shiny .5 0 -1.5 .5"), "{s}");
    let n = p
        .text
        .lines()
        .position(|l| l.contains("sphere matte .5 0 1.5"))
        .unwrap() as u32
        + 1;
    assert_eq!(p.origin(n).1, 11);
    let (p, _) = run_file(&d.join("examples/planet.ray"), &CppOptions::default()).unwrap();
    assert!(squeeze(&p.text).contains("2. | 6 | -.2 | planet.map | scale 0.7 0.7 0.7"));
    let (p, _) = run_file(&d.join("examples/glass.ray"), &CppOptions::default()).unwrap();
    let n = p.text.lines().position(|l| l.contains("torus")).unwrap() as u32 + 1;
    let (file, line) = p.origin(n);
    assert!(
        file.ends_with("glass.def.ray") && line == 7,
        "{file}:{line}"
    );
}

fn have_cpp() -> bool {
    std::process::Command::new("cpp")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn matches_gcc_cpp_on_cpp_ray() {
    if !have_cpp() {
        eprintln!("cpp not installed; skipped");
        return;
    }
    let path = own_cpp_scene();
    let out = std::process::Command::new("cpp")
        .arg("-P")
        .arg(&path)
        .output()
        .unwrap();
    let theirs = String::from_utf8_lossy(&out.stdout).into_owned();
    let (ours, _) = run_file(&path, &CppOptions::default()).unwrap();
    let toks = |s: &str| s.split_whitespace().map(str::to_string).collect::<Vec<_>>();
    assert_eq!(toks(&ours.text), toks(&theirs));
}

#[test]
fn external_cpp_line_markers() {
    if !have_cpp() {
        eprintln!("cpp not installed; skipped");
        return;
    }
    let path = own_cpp_scene();
    let p = preprocess_external("cpp", &path, &CppOptions::default()).unwrap();
    let n = p
        .text
        .lines()
        .position(|l| l.contains("sphere ball .7 -2 -2 .7"))
        .unwrap() as u32
        + 1;
    let (file, line) = p.origin(n);
    assert!(file.ends_with("cpp.ray"), "{file}");
    assert_eq!(line, 12);
    assert_eq!(p.source_line(n).as_deref(), Some("ROW(-2)"));
    // -D reaches the program.
    assert!(!p.text.contains("sphere grey 3 0 0 3"));
    let opts = parse_cpp_args("-DUNDEFINED").unwrap();
    let p = preprocess_external("cpp", &path, &opts).unwrap();
    assert!(p.text.contains("sphere grey 3 0 0 3"));
    assert!(preprocess_external("no-such-program-xyz", &path, &opts).is_err());
    let e = preprocess_external("false", &path, &CppOptions::default()).unwrap_err();
    assert!(e.message.contains("failed"), "{e}");
}

#[test]
fn marked_output_is_mapped() {
    let text = "# 1 \"a.ray\"\nx\n# 5 \"b.h\" 1\ny\nz\n# 3 \"a.ray\" 2\nw\n#pragma p\nv\n";
    let p = external::from_marked("a.ray", text, &mut |n| match n {
        "b.h" => Some(b"1\n2\n3\n4\nY\nZ\n".to_vec()),
        _ => None,
    });
    let lines: Vec<&str> = p.text.lines().collect();
    assert_eq!(lines, ["", "x", "", "y", "z", "", "w", "", "v"]);
    assert_eq!(p.origin(2), ("a.ray".into(), 1));
    assert_eq!(p.origin(4), ("b.h".into(), 5));
    assert_eq!(p.origin(5), ("b.h".into(), 6));
    assert_eq!(p.source_line(5).as_deref(), Some("Z"));
    assert_eq!(p.origin(7), ("a.ray".into(), 3));
    assert_eq!(p.origin(9), ("a.ray".into(), 5));
    assert_eq!(p.source_line(2), None);
}

/// Lines that name no macro are copied without being cut into tokens:
/// they come out exactly as written (blanks, tabs, comments blanked), on
/// their own lines, and names defined further down are still expanded
/// from their definition on.
#[test]
fn untouched_lines_are_copied_as_written() {
    let text = "sphere  1\t0 0 0 /* c */\n\n   \nbox X 0 0 1 1 1\n#define X 7\nbox X 0.00specpow\n#if 0\nX skipped\n#endif\n  ## x\n'a' X\n";
    let out = pp(text);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "sphere  1\t0 0 0");
    assert_eq!((lines[1], lines[2]), ("", ""));
    assert_eq!(lines[3], "box X 0 0 1 1 1", "not yet a macro");
    assert_eq!(lines[5], "box 7 0.00specpow", "a pp-number is no name");
    assert_eq!(lines[7], "", "skipped");
    assert_eq!(lines[9].trim(), "## x");
    assert_eq!(lines[10], "'a' 7");
    assert_eq!(lines.len(), 11);
}

/// Lines whose macros expand to their bodies as written are written
/// straight to the output: the text, its line table and the warnings are
/// the general expansion's, over lines mixing such macros with others
/// (function-like, self-referring, pasting, naming macros), literals,
/// comments, splices and odd spacing.
#[test]
fn verbatim_expansions_are_the_general_ones() {
    let defines = "#define TRI triangle rock\n#define E\n#define ONE 1\n#define SELF SELF x\n\
        #define F(a) a + a\n#define G F\n#define P a ## b\n#define N ONE\n#define S \"s\" 'c'\n\
        #define LONG a b c d e f g h\n#define A_WIDE_NAME y\n#define H(a, b) sphere a b\n\
        #define J(a) (a) -a\n#define K(a, b) a ## b\n#define V(...) __VA_ARGS__\n";
    let words = [
        "TRI",
        "E",
        "ONE",
        "SELF",
        "F",
        "F(2)",
        "G(3)",
        "P",
        "N",
        "S",
        "LONG",
        "A_WIDE_NAME",
        "x",
        "...",
        ".",
        "<",
        "=",
        "0.00specpow",
        "7",
        "-1.5",
        "(",
        ")",
        ",",
        "\"str\"",
        "'q'",
        "/* c */",
        "/* a\n b */",
        "\\\n",
        "+",
        "-",
        "__LINE__",
        "#x",
        "é",
        "\"open",
        "a.b",
        "..",
        ".5",
        "1e3",
        "H(1, -2)",
        "H((1, 2), 3)",
        "H(ONE, 2)",
        "H(,)",
        "H(1)",
        "H(1, 2, 3)",
        "H",
        "H(",
        "J(-1.5)",
        "J(TRI)",
        "J(J(1))",
        "K(1, 2)",
        "V(1)",
        "@",
        "1.5e-3",
        "-0.25",
        "1..5",
    ];
    let gaps = [" ", "", "  ", "\t", " \t "];
    let mut x: u64 = 7;
    let mut next = |n: usize| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) as usize % n
    };
    for _ in 0..6000 {
        let mut text = String::from(defines);
        for _ in 0..1 + next(12) {
            text.push_str(gaps[next(gaps.len())]);
            for _ in 0..next(8) {
                text.push_str(words[next(words.len())]);
                text.push_str(gaps[next(gaps.len())]);
            }
            text.push('\n');
        }
        let opts = CppOptions::default();
        let general = preprocess_without_shortcuts("t.ray", &text, &opts);
        let fast = preprocess("t.ray", &text, &opts);
        match (general, fast) {
            (Ok((g, gw)), Ok((f, fw))) => {
                assert_eq!(g.text, f.text, "{text}");
                assert_eq!(format!("{:?}", g.lines), format!("{:?}", f.lines), "{text}");
                assert_eq!(format!("{gw:?}"), format!("{fw:?}"), "{text}");
            }
            (Err(g), Err(f)) => assert_eq!(format!("{g:?}"), format!("{f:?}"), "{text}"),
            (g, f) => panic!("{text}: {g:?} vs {f:?}"),
        }
    }
}

/// Lines read from their bytes (`engine::fast`): lines opening with an
/// object-like macro or a call of a function-like one (of random
/// arguments, often numbers of every form only), or naming none, with
/// random rests (numbers, odd spacing, tabs, punctuators that may run on
/// into a body's last token, other macros, literals, comments, splices,
/// `\r\n`, non-ASCII), between `#if` blocks, redefinitions and errors: the text,
/// its line table, the warnings and the errors are those of the general
/// expansion.
#[test]
fn lines_read_from_bytes_are_expanded_as_by_tokens() {
    let defines = [
        "#define TRI triangle rock\n",
        "#define E\n",
        "#define ONE 1\n",
        "#define SLASH a /\n",
        "#define DOT x .\n",
        "#define MINUS -\n",
        "#define LONG_NAME_HERE y\n",
        "#define SURF_0 applysurf diffuse 0.65 0.00 0.00 specpow 40.00\n",
        "#define ATOM(r, x, y, z) sphere r x y z\n",
        "#define H(a, b) sphere a b\n",
        "#define W(a) a w\n",
        "#define M(a, b) a-b\n",
        "#define G(a) /a\n",
        "#define N(a) ONE a\n",
        "#define Q(a, b) a b\n",
        "#define T(a, b, c) tri c-b+a\n",
        "#undef ONE\n",
        "#define TRI tri\n",
    ];
    let heads = [
        "TRI",
        "E",
        "ONE",
        "SLASH",
        "DOT",
        "MINUS",
        "LONG_NAME_HERE",
        "SURF_0",
        "ATOM(1, 2, 3, 4)",
        "ATOM(0.5,-1,  -2 ,\t3)",
        "ATOM (1E+5, .5, -.5, +2)",
        "ATOM(1.5e-3,2e,1..5 ,--1 )",
        "ATOM( 1 , - 2,3 ,4)  ",
        "Q(1, 2)",
        "T(1,2,3)",
        "T(-1, +1, 1e)",
        "ATOM(1, 2, 3)",
        "ATOM(",
        "ATOM",
        "H((1, 2), -3)",
        "H(,)",
        "W(-1)",
        "W()",
        "M(1, 2)",
        "M(-, -)",
        "G(/)",
        "G(*)",
        "N(2)",
        "cylinder",
        "disc",
        "x",
    ];
    let words = [
        "-10",
        "0",
        "-9.971751",
        "1e-5",
        "1.e5",
        ".5",
        "/",
        "*",
        "=",
        "-",
        "(",
        ")",
        ",",
        "TRI",
        "ONE",
        "H(1, 2)",
        "x",
        "é",
        "\"s\"",
        "'c",
        "/* c */",
        "// c",
        "\\\n",
        "__LINE__",
        "#",
        "a.b",
        "..",
        "0.00specpow",
        "$",
        "+3",
        "1E+5",
        "-.5",
        "0x1F",
        "2e",
        "e5",
        ".e5",
        "1.5e-3",
        "--1",
        "5.",
    ];
    let numbers = [
        "-10",
        "0",
        "-9.971751",
        "1e-5",
        "1.e5",
        ".5",
        "-",
        "+3",
        "1E+5",
        "-.5",
        "2e",
        "1.5e-3",
        "--1",
        "5.",
    ];
    let gaps = [" ", " ", " ", "", "  ", "\t", " \r"];
    let mut x: u64 = 13;
    let mut next = |n: usize| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) as usize % n
    };
    for _ in 0..12_000 {
        let mut text = String::new();
        if next(2) == 0 {
            for d in defines
                .iter()
                .filter(|d| d.starts_with("#define ATOM(") || d.starts_with("#define T("))
            {
                text.push_str(d);
            }
        }
        for _ in 0..1 + next(14) {
            match next(12) {
                0 => text.push_str(defines[next(defines.len())]),
                1 => text.push_str("#if 0\nTRI 1 2 /* x\n#endif\n"),
                2 => text.push_str("#if 1\n"),
                3 => text.push_str("#endif\n"),
                _ => {
                    if next(4) == 0 {
                        text.push_str(gaps[next(gaps.len())]);
                    }
                    // Often a call of numbers only, alone on its line,
                    // as read from its bytes.
                    let plain = next(2) == 0;
                    if next(3) == 0 {
                        // A call of random arguments.
                        let calls = [
                            ("ATOM(", 4),
                            ("ATOM (", 4),
                            ("H(", 2),
                            ("W(", 1),
                            ("M(", 2),
                            ("G(", 1),
                            ("N(", 1),
                            ("Q(", 2),
                            ("T(", 3),
                        ];
                        let (call, params) = calls[next(calls.len())];
                        text.push_str(call);
                        let count = match next(4) {
                            0 => next(6),
                            _ if plain => params,
                            _ => next(6),
                        };
                        for k in 0..count {
                            if k > 0 {
                                text.push_str([",", ", ", " , ", ",\t"][next(4 - plain as usize)]);
                            }
                            for j in 0..next(4) {
                                if j > 0 {
                                    text.push_str(gaps[next(if plain { 5 } else { gaps.len() })]);
                                }
                                text.push_str(if plain {
                                    numbers[next(numbers.len())]
                                } else {
                                    words[next(words.len())]
                                });
                            }
                        }
                        if next(8) > 0 {
                            text.push(')');
                        }
                    } else {
                        text.push_str(heads[next(heads.len())]);
                    }
                    for _ in 0..if plain { next(2) * next(10) } else { next(10) } {
                        text.push_str(gaps[next(gaps.len())]);
                        text.push_str(words[next(words.len())]);
                    }
                    if next(6) == 0 {
                        text.push_str(gaps[next(gaps.len())]);
                    }
                    text.push_str(if next(5) == 0 { "\r\n" } else { "\n" });
                }
            }
            if next(3) == 0 {
                text.insert_str(0, defines[next(defines.len())]);
            }
        }
        let opts = CppOptions::default();
        let general = preprocess_without_shortcuts("t.ray", &text, &opts);
        let fast = preprocess("t.ray", &text, &opts);
        match (general, fast) {
            (Ok((g, gw)), Ok((f, fw))) => {
                assert_eq!(g.text, f.text, "{text:?}");
                assert_eq!(
                    format!("{:?}", g.lines),
                    format!("{:?}", f.lines),
                    "{text:?}"
                );
                assert_eq!(format!("{gw:?}"), format!("{fw:?}"), "{text:?}");
            }
            (Err(g), Err(f)) => assert_eq!(format!("{g:?}"), format!("{f:?}"), "{text:?}"),
            (g, f) => panic!("{text:?}: {g:?} vs {f:?}"),
        }
    }
}
