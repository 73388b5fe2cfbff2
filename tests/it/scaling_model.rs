//! The scaling model (`scripts/scaling_model`, Python) copies the scheduler's constants from
//! `src/dist/schedule.rs`; this test reads both files and checks that the copies agree, so the
//! model cannot drift from the scheduler it predicts. Every `const` of schedule.rs must have an
//! assignment of the same name and value in the model.
use distray::dist::Message;
use distray::dist::protocol::Task;
use distray::render::Rect;
use std::collections::BTreeMap;
use std::path::Path;

fn read(path: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The value of a constant expression of either language: number literals (with `_`
/// separators, `e` exponents), `a << b` and `a + b`.
fn value(expr: &str) -> f64 {
    let expr = expr.trim();
    if let Some((a, b)) = expr.split_once('+') {
        return value(a) + value(b);
    }
    if let Some((a, b)) = expr.split_once("<<") {
        return (value(a) as u64).checked_shl(value(b) as u32).unwrap() as f64;
    }
    expr.replace('_', "")
        .parse()
        .unwrap_or_else(|e| panic!("`{expr}` is not a number: {e}"))
}

/// `[pub] const NAME: TYPE = EXPR;` at the start of a line of Rust.
fn rust_consts(src: &str) -> BTreeMap<String, f64> {
    src.lines()
        .filter_map(|l| {
            let l = l.strip_prefix("pub ").unwrap_or(l);
            let (name, rest) = l.strip_prefix("const ")?.split_once(':')?;
            let (_, expr) = rest.split_once('=')?;
            Some((
                name.trim().to_string(),
                value(expr.trim_end().strip_suffix(';')?),
            ))
        })
        .collect()
}

/// `NAME = EXPR  # comment` at the start of a line of Python, for upper-case names.
fn python_consts(src: &str) -> BTreeMap<String, f64> {
    src.lines()
        .filter_map(|l| {
            let (name, expr) = l.split_once(" = ")?;
            let upper = |c: char| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_';
            if name.is_empty() || !name.chars().all(upper) {
                return None;
            }
            let expr = expr.split('#').next().unwrap();
            let numeric = |c: char| c.is_ascii_digit() || " .+<_e-".contains(c);
            expr.chars()
                .all(numeric)
                .then(|| (name.to_string(), value(expr)))
        })
        .collect()
}

#[test]
fn the_model_uses_the_schedulers_constants() {
    let rust = rust_consts(&read("src/dist/schedule.rs"));
    let python = python_consts(&read("scripts/scaling_model"));
    for name in ["SHARE", "BAND", "MIN_SAMPLES", "MAX_TASK_SECONDS"] {
        assert!(
            rust.contains_key(name),
            "schedule.rs has no {name}: {rust:?}"
        );
    }
    for (name, v) in &rust {
        assert_eq!(
            python.get(name),
            Some(v),
            "scripts/scaling_model's {name} differs from src/dist/schedule.rs's ({v})"
        );
    }
}

#[test]
fn the_model_caps_growth_as_the_scheduler_does() {
    // schedule.rs: no fresh task over twice the largest finished one, `(2 * self.largest_done)`.
    let src = read("src/dist/schedule.rs");
    let (before, _) = src
        .split_once(" * self.largest_done")
        .expect("schedule.rs caps task sizes by a multiple of largest_done");
    let factor = before.rsplit(['(', ' ']).next().unwrap();
    let python = python_consts(&read("scripts/scaling_model"));
    assert_eq!(python.get("GROWTH"), Some(&value(factor)));
}

#[test]
fn the_model_counts_a_trace_message_as_the_protocol_does() {
    let trace = Message::Trace(Task {
        id: 1,
        rect: Rect {
            x: 0,
            y: 0,
            w: 8,
            h: 8,
        },
        samples: 0..16,
    });
    let python = python_consts(&read("scripts/scaling_model"));
    assert_eq!(
        python.get("TRACE_BYTES"),
        Some(&(trace.encoded_len() as f64))
    );
}

#[test]
fn the_parsers_read_both_languages() {
    let rust = rust_consts("/// doc\nconst A: u64 = 1 << 12;\npub const B: f64 = 20e-6;\n");
    assert_eq!(rust["A"], 4096.0);
    assert_eq!(rust["B"], 20e-6);
    let py = python_consts("A = 1 << 12\nB = 0.25  # note\nC = 3 + 32\nlower = 1\nD = f(x)\n");
    assert_eq!((py["A"], py["B"], py["C"]), (4096.0, 0.25, 35.0));
    assert!(!py.contains_key("lower") && !py.contains_key("D"));
}
