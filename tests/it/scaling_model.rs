//! The scaling model (`scripts/scaling_model`, Python) copies the scheduler's constants from
//! `src/dist/schedule.rs`, the worker's from `src/dist/pieces.rs`, the tasks in flight from
//! `src/dist/peer.rs` and the sizes of a result from `src/dist/protocol.rs`; these tests read
//! the files and check that the copies agree, so the model cannot drift from the code it
//! predicts. Every `const` of schedule.rs must have an assignment of the same name and value in
//! the model, every `const` of pieces.rs one named `PIECES_` and its name. Beyond the
//! constants, the model's scheduler and pieces cut a fixed script as the Rust's do, line for
//! line, and its self-test passes.
use distray::dist::Message;
use distray::dist::pieces;
use distray::dist::protocol::{PIXEL_BYTES, Task, TaskStats, Traced};
use distray::dist::schedule::{Crew, Scheduler};
use distray::render::Rect;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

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

/// `[pub] const NAME: TYPE = EXPR;` at the start of a line of Rust, for numeric EXPRs (not
/// calls such as `Duration::from_secs(2)`).
fn rust_consts(src: &str) -> BTreeMap<String, f64> {
    src.lines()
        .filter_map(|l| {
            let l = l.strip_prefix("pub ").unwrap_or(l);
            let (name, rest) = l.strip_prefix("const ")?.split_once(':')?;
            let (_, expr) = rest.split_once('=')?;
            let expr = expr.trim_end().strip_suffix(';')?;
            (!expr.contains('(')).then(|| (name.trim().to_string(), value(expr)))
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
    let rust = rust_consts(
        "/// doc\nconst A: u64 = 1 << 12;\npub const B: f64 = 20e-6;\nconst C: D = D::f(2);\n",
    );
    assert_eq!(rust["A"], 4096.0);
    assert_eq!(rust["B"], 20e-6);
    assert!(!rust.contains_key("C"));
    let py = python_consts("A = 1 << 12\nB = 0.25  # note\nC = 3 + 32\nlower = 1\nD = f(x)\n");
    assert_eq!((py["A"], py["B"], py["C"]), (4096.0, 0.25, 35.0));
    assert!(!py.contains_key("lower") && !py.contains_key("D"));
}

#[test]
fn the_model_cuts_pieces_with_the_workers_constants() {
    let rust = rust_consts(&read("src/dist/pieces.rs"));
    let python = python_consts(&read("scripts/scaling_model"));
    for name in ["PER_THREAD", "MIN_PIXELS", "STEP"] {
        assert!(rust.contains_key(name), "pieces.rs has no {name}: {rust:?}");
    }
    for (name, v) in &rust {
        assert_eq!(
            python.get(&format!("PIECES_{name}")),
            Some(v),
            "scripts/scaling_model's PIECES_{name} differs from src/dist/pieces.rs's {name} ({v})"
        );
    }
}

#[test]
fn the_model_leads_groups_as_the_relay_does() {
    // relay.rs: each rank kept AHEAD pieces ahead; groups.rs: groups of AUTO_SIZE ranks
    // above AUTO_ABOVE worker ranks.
    let python = python_consts(&read("scripts/scaling_model"));
    let relay = rust_consts(&read("src/dist/relay.rs"));
    assert_eq!(
        python.get("RELAY_AHEAD"),
        relay.get("AHEAD"),
        "relay.rs's AHEAD"
    );
    assert!(
        relay.contains_key("AHEAD"),
        "relay.rs has no AHEAD: {relay:?}"
    );
    let groups = rust_consts(&read("src/dist/groups.rs"));
    for name in ["AUTO_SIZE", "AUTO_ABOVE"] {
        assert!(
            groups.contains_key(name),
            "groups.rs has no {name}: {groups:?}"
        );
        assert_eq!(
            python.get(&format!("GROUPS_{name}")),
            groups.get(name),
            "scripts/scaling_model's GROUPS_{name} differs from src/dist/groups.rs's {name}"
        );
    }
}

#[test]
fn the_model_keeps_as_many_tasks_in_flight_as_the_server() {
    // peer.rs: `pub fn target(&self) -> usize { N }`, the tasks a worker is kept ahead.
    let src = read("src/dist/peer.rs");
    let (_, body) = src
        .split_once("pub fn target(&self) -> usize {")
        .expect("peer.rs has Peer::target");
    let (body, _) = body.split_once('}').unwrap();
    let python = python_consts(&read("scripts/scaling_model"));
    assert_eq!(
        python.get("IN_FLIGHT"),
        Some(&value(body)),
        "scripts/scaling_model's IN_FLIGHT differs from Peer::target ({})",
        body.trim()
    );
}

#[test]
fn the_model_counts_a_result_as_the_protocol_does() {
    let python = python_consts(&read("scripts/scaling_model"));
    let src = rust_consts(&read("src/dist/protocol.rs"));
    assert_eq!(src.get("PIXEL_BYTES"), Some(&(PIXEL_BYTES as f64)));
    assert_eq!(python.get("PIXEL_BYTES"), Some(&(PIXEL_BYTES as f64)));
    let traced = |pixels: usize| {
        Message::Traced(Box::new(Traced {
            task: Task {
                id: 1,
                rect: Rect {
                    x: 0,
                    y: 0,
                    w: pixels as u32,
                    h: 1,
                },
                samples: 0..16,
            },
            sum: vec![[0.0; 3]; pixels],
            sum_sq: vec![[0.0; 3]; pixels],
            stats: TaskStats::default(),
        }))
        .encoded_len() as f64
    };
    assert_eq!(python.get("TRACED_HEADER"), Some(&traced(0)));
    assert_eq!(
        traced(5),
        traced(0) + 5.0 * python["PIXEL_BYTES"],
        "a Traced's bytes per pixel"
    );
}

/// `scripts/scaling_model ARGS`' standard output, or None where there is no python3.
fn model(args: &[&str]) -> Option<String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/scaling_model");
    let out = match Command::new("python3").arg(&script).args(args).output() {
        Ok(out) => out,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!("no python3: scripts/scaling_model {args:?} not run");
            return None;
        }
        Err(e) => panic!("python3 {}: {e}", script.display()),
    };
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        out.status.success(),
        "scripts/scaling_model {args:?} failed:\n{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(stdout)
}

/// The script of `scaling_model --print-cut`, on the Rust's scheduler and pieces: a 3840x2160
/// frame of 64 samples, 1024 workers of 8192 threads, tasks for workers of 8, 3 and 1 threads
/// in turn; from the 17th task on, each observed as it is cut, at 1 µs per sample times 1,
/// 1.25, ... 2. A line per task, `x y w h pieces`, and every 16th its pieces.
fn rust_cut() -> Vec<String> {
    let mut s = Scheduler::new(3840, 2160, 0..64);
    let crew = Crew {
        workers: 1024,
        threads: 8192,
    };
    let mut lines = Vec::new();
    let mut k = 0usize;
    while let Some(t) = s.next(crew, [8, 3, 1][k % 3]) {
        let threads = [8u32, 3, 1][k % 3];
        let r = t.rect;
        let n = pieces::count(r, threads as usize);
        let mut line = format!("{} {} {} {} {n}", r.x, r.y, r.w, r.h);
        if k.is_multiple_of(16) {
            for p in pieces::split(r, n) {
                line += &format!(" {},{},{},{}", p.x, p.y, p.w, p.h);
            }
        }
        lines.push(line);
        if k >= 16 {
            let px = r.pixel_count();
            let busy = px as f64 * 64.0 * 1e-6 * (1.0 + (k % 5) as f64 * 0.25);
            s.observe(px, 64, busy, threads);
        }
        k += 1;
    }
    lines
}

#[test]
fn the_model_cuts_tasks_and_pieces_as_the_rust_does() {
    let Some(out) = model(&["--print-cut"]) else {
        return;
    };
    let rust = rust_cut();
    let python: Vec<&str> = out.lines().collect();
    for (i, (r, p)) in rust.iter().zip(&python).enumerate() {
        assert_eq!(r, p, "task {}: the Rust's cut, then the model's", i + 1);
    }
    assert_eq!(rust.len(), python.len(), "tasks cut");
    assert!(rust.len() > 1000, "{} tasks", rust.len());
}

#[test]
fn the_model_passes_its_self_test() {
    // Its scheduler against the numbers of schedule.rs's and pieces.rs's tests, a real run's
    // task log re-cut, the simulation against closed forms, and the hierarchy: every pixel
    // once per sample range with and without groups, rank 0's messages down by the group
    // factor. About 15 s.
    let Some(out) = model(&["--self-test"]) else {
        return;
    };
    assert!(!out.contains("FAIL"), "{out}");
}
