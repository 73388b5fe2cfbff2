#!/usr/bin/env python3
"""Equal-time error of Mitsuba 3 on its Cornell box: timed renders at a list of spp, their relMSE.

Part of scripts/bench-mitsuba-error.sh (which runs it interleaved with distray); usable alone.

Scene: mitsuba.cornell_box() with film.rfilter = {'type': 'box'}, the `path` integrator with the
max_depth of distray's scenes/cornell.toml (read from it), and that file's resolution (checked
against the film's). Both renderers count max_depth in path segments (1 = emitters seen directly,
2 = direct light only; Russian roulette from 5 segments), so the value is passed through as it is.

Subcommands (run with the venv of ../shared/PEERS.md, DRJIT_LIBLLVM_PATH set or defaulted):

  reference --spp 8192 --splits 8 --seed 1000003 -o ref.exr
      A high-spp reference: K independent renders of spp/K each (seeds seed..seed+K-1), averaged.
      Splitting bounds one render's length; the mean is the same estimator.

  render --spp 1,2,4 --seed 1 --reference own.exr [--cross-reference other.exr] \
         [--csv rows.csv] [--warmup-csv warm.csv] [--stop-after SECONDS]
      One untimed warm-up render per Dr.Jit kernel class first (1 spp; and 3 spp if any count is
      not a power of two: Mitsuba 3.9.1 compiles a different path kernel for the two classes), so
      kernel compilation (or the ~/.drjit cache load) is not timed; then a second untimed 1-spp
      render whose time is the steady-state cost of a tiny render. Then, per spp, one render with
      `seed`: the time is mi.render(...) plus forcing the result to host memory (img.numpy()),
      nothing else. Appends CSV rows
        renderer,spp,seed,seconds,rel_mse,rel_mse_cross,rmse
      (header written when the file is new; rel_mse_cross empty without --cross-reference).
      --stop-after: skip the remaining spp once a render took at least this long.

  error --reference own.exr [--cross-reference other.exr] IMAGE.exr...
      relMSE and RMSE of EXR images (any renderer's) against the reference(s), one JSON line each.

  summary --csv rows.csv --budgets 2,8,30 [--ref-spp distray=N,mitsuba=M] [-o summary.txt]
      Interpolates log(relMSE) against log(seconds) linearly between neighbouring measured points
      of each renderer to get the error at exactly each budget, and prints the table.

relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + 1e-2), as distray's `converge`
and `diff` compute it (src/render/error.rs); RMSE = sqrt(mean (x - ref)^2).

Threads: --threads N calls dr.set_thread_count(N) (default 2), as scripts/bench.sh does.
Everything the libraries print goes to stderr; stdout gets only this script's own lines.
"""
import argparse
import json
import math
import os
import sys
import time

os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REL_EPSILON = 1e-2
CSV_HEADER = "renderer,spp,seed,seconds,rel_mse,rel_mse_cross,rmse"


def scene_settings(path):
    """(width, height, max_depth, integrator) from distray's scene TOML."""
    import tomllib
    with open(path, "rb") as f:
        r = tomllib.load(f).get("render", {})
    return r.get("width", 512), r.get("height", 512), r.get("max_depth", 8), r.get("integrator", "path")


def parse_spp(s):
    v = [int(x) for x in s.split(",") if x.strip()]
    if not v or min(v) < 1:
        raise argparse.ArgumentTypeError("spp list like 1,2,4,8 (each >= 1)")
    return v


def parse_budgets(s):
    v = [float(x) for x in s.split(",") if x.strip()]
    if not v or min(v) <= 0:
        raise argparse.ArgumentTypeError("budgets like 2,8,30 (seconds > 0)")
    return v


def quiet_stdout():
    """Send fd 1 (Mitsuba's C++ logger writes there) to stderr; return a writer to the real one."""
    sys.stdout.flush()
    real = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    return real


def load_mitsuba(threads, scene_toml):
    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    mi.set_log_level(mi.LogLevel.Warn)
    default_threads = dr.thread_count()
    dr.set_thread_count(threads)
    w, h, max_depth, integrator = scene_settings(scene_toml)
    if integrator != "path":
        sys.exit(f"{scene_toml}: integrator {integrator!r}, expected 'path'")
    d = mi.cornell_box()
    d["sensor"]["film"]["rfilter"] = {"type": "box"}
    d["sensor"]["film"]["width"], d["sensor"]["film"]["height"] = w, h
    # Both count path segments: distray's max_depth N is Mitsuba's max_depth N (rr_depth 5 both).
    d["integrator"] = {"type": "path", "max_depth": max_depth}
    scene = mi.load_dict(d)
    assert tuple(scene.sensors()[0].film().size()) == (w, h)
    return dr, mi, scene, (w, h, max_depth), default_threads


def read_exr(path):
    import numpy as np
    import mitsuba as mi
    if mi.variant() is None:
        mi.set_variant("llvm_ad_rgb")
    b = mi.Bitmap(path)
    if b.pixel_format() not in (mi.Bitmap.PixelFormat.RGB, mi.Bitmap.PixelFormat.RGBA):
        sys.exit(f"{path}: pixel format {b.pixel_format()}, expected RGB")
    a = np.array(b, dtype=np.float64)
    return a[:, :, :3]


def errors(img, ref):
    import numpy as np
    if img.shape != ref.shape:
        sys.exit(f"image {img.shape} vs reference {ref.shape}")
    if not np.isfinite(ref).all():
        sys.exit("the reference has NaN or infinite values")
    d2 = (img.astype(np.float64) - ref) ** 2
    return float(np.mean(d2 / (ref * ref + REL_EPSILON))), float(np.sqrt(np.mean(d2)))


def write_exr(mi, np, path, arr):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    mi.Bitmap(np.ascontiguousarray(arr, dtype=np.float32),
              pixel_format=mi.Bitmap.PixelFormat.RGB).write(path)


def timed_render(dr, mi, np, scene, spp, seed):
    t0 = time.perf_counter()
    img = mi.render(scene, spp=spp, seed=seed)
    arr = img.numpy()  # forces evaluation: the llvm variant is lazy
    return time.perf_counter() - t0, arr


def cache_files():
    d = os.path.expanduser("~/.drjit")
    return len(os.listdir(d)) if os.path.isdir(d) else 0


def cmd_reference(a):
    out = quiet_stdout()
    import numpy as np
    dr, mi, scene, (w, h, md), default_threads = load_mitsuba(a.threads, a.scene)
    if a.spp % a.splits:
        sys.exit("--spp must be a multiple of --splits")
    each = a.spp // a.splits
    np.asarray(mi.render(scene, spp=1 if each & (each - 1) == 0 else 3, seed=2**31 - 1).numpy())
    acc = np.zeros((h, w, 3), np.float64)
    seconds = 0.0
    for k in range(a.splits):
        dt, arr = timed_render(dr, mi, np, scene, each, a.seed + k)
        seconds += dt
        acc += arr
        print(f"mitsuba reference split {k + 1}/{a.splits}: seed {a.seed + k}, {each} spp, {dt:.2f} s",
              file=sys.stderr, flush=True)
    # Mitsuba 3.9.1's EXR writer uses the same thread pool; it deadlocks with no workers.
    dr.set_thread_count(max(default_threads, 2))
    write_exr(mi, np, a.output, acc / a.splits)
    print(json.dumps({"renderer": "mitsuba", "reference": a.output, "spp": a.spp, "splits": a.splits,
                      "seed": a.seed, "max_depth": md, "seconds": round(seconds, 4)}), file=out)


def cmd_render(a):
    out = quiet_stdout()
    import numpy as np
    t_import = time.perf_counter()
    dr, mi, scene, (w, h, md), _ = load_mitsuba(a.threads, a.scene)
    t_load = time.perf_counter() - t_import
    ref = read_exr(a.reference)
    cross = read_exr(a.cross_reference) if a.cross_reference else None
    if ref.shape != (h, w, 3):
        sys.exit(f"{a.reference}: {ref.shape[1]}x{ref.shape[0]}, renders are {w}x{h}")

    # Warm-up: compile (or load from ~/.drjit) every kernel the timed renders use.
    files0 = cache_files()
    classes = sorted({1 if s & (s - 1) == 0 else 3 for s in a.spp})
    warm = []
    for ws in classes:
        dt, _ = timed_render(dr, mi, np, scene, ws, 2**31 - 1)
        warm.append((ws, dt))
    dt_steady, _ = timed_render(dr, mi, np, scene, 1, 2**31 - 2)
    warm_rec = {"scene_load_seconds": round(t_load, 4),
                "warmup": [{"spp": s, "seconds": round(t, 4)} for s, t in warm],
                "steady_1spp_seconds": round(dt_steady, 4),
                "new_kernel_cache_files": cache_files() - files0,
                "max_depth": md, "threads": a.threads}
    print("mitsuba warm-up (untimed): " + json.dumps(warm_rec), file=sys.stderr, flush=True)

    rows = []
    for spp in a.spp:
        dt, arr = timed_render(dr, mi, np, scene, spp, a.seed)
        rel, rmse = errors(arr, ref)
        relc = errors(arr, cross)[0] if cross is not None else None
        row = f"mitsuba,{spp},{a.seed},{dt:.6f},{rel:.9e},{'' if relc is None else f'{relc:.9e}'},{rmse:.9e}"
        rows.append(row)
        print(f"mitsuba: {spp} spp (seed {a.seed}): {dt:.3f} s, relMSE {rel:.3e}"
              + ("" if relc is None else f", vs cross reference {relc:.3e}"), file=sys.stderr, flush=True)
        print(row, file=out)
        if a.stop_after is not None and dt >= a.stop_after:
            break
    if a.csv:
        new = not os.path.exists(a.csv)
        with open(a.csv, "a") as f:
            if new:
                f.write(CSV_HEADER + "\n")
            f.write("".join(r + "\n" for r in rows))
    # Kernels compiled during the timed renders (0 when the warm-up covered them all; only
    # meaningful when the cache did not already hold them, e.g. with a fresh HOME).
    timed_new = cache_files() - files0 - warm_rec["new_kernel_cache_files"]
    if timed_new:
        print(f"mitsuba: WARNING: {timed_new} kernel(s) compiled during the timed renders", file=sys.stderr)
    if a.warmup_csv:
        new = not os.path.exists(a.warmup_csv)
        with open(a.warmup_csv, "a") as f:
            if new:
                f.write("first_spp,warmup_spp,warmup_seconds,steady_1spp_seconds,new_kernel_cache_files,"
                        "timed_new_kernel_cache_files,scene_load_seconds,home\n")
            f.write(f"{a.spp[0]},{'+'.join(str(s) for s, _ in warm)},"
                    f"{'+'.join(f'{t:.4f}' for _, t in warm)},{dt_steady:.4f},"
                    f"{warm_rec['new_kernel_cache_files']},{timed_new},{t_load:.4f},"
                    f"{os.path.expanduser('~')}\n")


def cmd_error(a):
    out = quiet_stdout()
    ref = read_exr(a.reference)
    cross = read_exr(a.cross_reference) if a.cross_reference else None
    for p in a.images:
        img = read_exr(p)
        rel, rmse = errors(img, ref)
        rec = {"image": p, "rel_mse": rel, "rmse": rmse}
        if cross is not None:
            rec["rel_mse_cross"], rec["rmse_cross"] = errors(img, cross)
        print(json.dumps(rec), file=out)


def interp(points, budget):
    """Log-log linear interpolation at `budget` between neighbouring measured (seconds, value)
    points taken in spp order; None when the budget is outside the measured seconds."""
    for (t0, v0), (t1, v1) in zip(points, points[1:]):
        lo, hi = min(t0, t1), max(t0, t1)
        if lo <= budget <= hi:
            if t1 == t0:
                return math.sqrt(v0 * v1)
            f = (math.log(budget) - math.log(t0)) / (math.log(t1) - math.log(t0))
            return math.exp(math.log(v0) + f * (math.log(v1) - math.log(v0)))
    return None


def cmd_summary(a):
    import csv
    rows = {}
    with open(a.csv) as f:
        for r in csv.DictReader(f):
            rows.setdefault(r["renderer"], []).append(r)
    ref_spp = {}
    for kv in (a.ref_spp or "").split(","):
        if "=" in kv:
            k, v = kv.split("=")
            ref_spp[k] = int(v)
    lines = []
    say = lines.append

    series = {}
    for name, rs in rows.items():
        # Mean over repeats (rows with the same spp), in spp order.
        by = {}
        for r in rs:
            by.setdefault(int(r["spp"]), []).append(r)
        pts = []
        for spp in sorted(by):
            g = by[spp]
            mean = lambda k: sum(float(x[k]) for x in g) / len(g)  # noqa: E731
            cross = [x["rel_mse_cross"] for x in g]
            pts.append({"spp": spp, "seconds": mean("seconds"), "own": mean("rel_mse"),
                        "cross": (sum(float(c) for c in cross) / len(g)) if all(cross) else None})
        series[name] = pts

    def at(name, budget, key):
        pts = series.get(name, [])
        if key == "spp":
            return interp([(p["seconds"], p["spp"]) for p in pts], budget)
        if key == "corr":
            m = ref_spp.get(name)
            if not m:
                return None
            # relMSE against an independent M-spp reference of the same estimator has expectation
            # about v/N + v/M; the render's own variance part is the fraction M/(N+M) of it.
            return interp([(p["seconds"], p["own"] * m / (p["spp"] + m)) for p in pts], budget)
        if any(p[key] is None for p in pts):
            return None
        return interp([(p["seconds"], p[key]) for p in pts], budget)

    fmt = lambda v, f="{:.3e}": "n/a" if v is None else f.format(v)  # noqa: E731
    ratio = lambda m, d: None if m is None or d is None else m / d  # noqa: E731

    say("Equal-time error, Cornell box (distray scenes/cornell.toml vs mitsuba.cornell_box(), box filter,")
    say("path tracing); log(relMSE) interpolated linearly in log(seconds) between measured points.")
    say("Render time only (scene load excluded; Mitsuba's kernel compilation excluded by a warm-up).")
    say("")
    say("A. Each renderer against its OWN converged reference (variance only: the equal-time figure)")
    say(f"{'budget s':>8} {'distray spp':>11} {'distray relMSE':>14} {'mitsuba spp':>11} "
        f"{'mitsuba relMSE':>14} {'mitsuba/distray':>15} {'ref-noise corr.':>15}")
    for b in a.budgets:
        d, m = at("distray", b, "own"), at("mitsuba", b, "own")
        dc, mc = at("distray", b, "corr"), at("mitsuba", b, "corr")
        say(f"{b:>8g} {fmt(at('distray', b, 'spp'), '{:.0f}'):>11} {fmt(d):>14} "
            f"{fmt(at('mitsuba', b, 'spp'), '{:.0f}'):>11} {fmt(m):>14} "
            f"{fmt(ratio(m, d), '{:.3f}'):>15} {fmt(ratio(mc, dc), '{:.3f}'):>15}")
    say("  spp: interpolated (log-log) at the budget. ratio > 1: distray is more accurate at equal time.")
    say("  'ref-noise corr.': the ratio after scaling each point by")
    say("  M/(N+M) (N = its spp, M = its reference's spp), removing the reference's own variance.")
    say("")
    say("B. Both against MITSUBA's reference (includes any bias between the two renderers)")
    say(f"{'budget s':>8} {'distray relMSE':>14} {'mitsuba relMSE':>14} {'mitsuba/distray':>15}")
    for b in a.budgets:
        d, m = at("distray", b, "cross"), at("mitsuba", b, "own")
        say(f"{b:>8g} {fmt(d):>14} {fmt(m):>14} {fmt(ratio(m, d), '{:.3f}'):>15}")
    say("")
    say("Measured points (mean over repeats):")
    say(f"{'renderer':>8} {'spp':>6} {'seconds':>9} {'Msamples/s':>10} {'relMSE own':>11} {'vs mitsuba ref':>14}")
    for name in ("distray", "mitsuba"):
        for p in series.get(name, []):
            msps = (a.pixels * p["spp"] / p["seconds"] / 1e6) if p["seconds"] > 0 else float("nan")
            say(f"{name:>8} {p['spp']:>6} {p['seconds']:>9.3f} {msps:>10.3f} {p['own']:>11.3e} "
                f"{fmt(p['cross'] if name == 'distray' else p['own']):>14}")
    for name in ("distray", "mitsuba"):
        pts = series.get(name, [])
        if pts and (max(p["seconds"] for p in pts) < max(a.budgets) or pts[0]["seconds"] > min(a.budgets)):
            say(f"note: {name}'s measured times ({pts[0]['seconds']:.3g}..{max(p['seconds'] for p in pts):.3g} s) "
                f"do not cover every budget; those cells are n/a")
    if a.ref_vs_ref is not None and all(series.get(n) and ref_spp.get(n) for n in ("distray", "mitsuba")):
        # Per-sample relative variance v from each renderer's highest-spp point (relMSE ~ v/N + v/M),
        # then the reference-vs-reference relMSE the two references' noise alone would give.
        noise = 0.0
        for n in ("distray", "mitsuba"):
            p, m = series[n][-1], ref_spp[n]
            noise += p["own"] / (1 / p["spp"] + 1 / m) / m
        say("")
        say(f"Reference vs reference: relMSE {a.ref_vs_ref:.4e}; the references' noise alone predicts "
            f"{noise:.4e} (ratio {a.ref_vs_ref / noise:.3f}; ~1 means no visible bias, the excess "
            f"{a.ref_vs_ref - noise:+.2e} estimates the squared bias in relMSE units)")
    text = "\n".join(lines) + "\n"
    if a.output:
        with open(a.output, "a") as f:
            f.write(text)
    sys.stdout.write(text)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    scene = os.path.join(REPO, "scenes", "cornell.toml")

    r = sub.add_parser("reference")
    r.add_argument("--spp", type=int, required=True)
    r.add_argument("--splits", type=int, default=1)
    r.add_argument("--seed", type=int, default=1000003)
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--scene", default=scene, help="distray scene TOML giving size and max_depth")
    r.add_argument("-o", "--output", required=True)

    r = sub.add_parser("render")
    r.add_argument("--spp", type=parse_spp, required=True)
    r.add_argument("--seed", type=int, default=1)
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--scene", default=scene)
    r.add_argument("--reference", required=True)
    r.add_argument("--cross-reference")
    r.add_argument("--csv")
    r.add_argument("--warmup-csv")
    r.add_argument("--stop-after", type=float)

    r = sub.add_parser("error")
    r.add_argument("--reference", required=True)
    r.add_argument("--cross-reference")
    r.add_argument("images", nargs="+")

    r = sub.add_parser("summary")
    r.add_argument("--csv", required=True)
    r.add_argument("--budgets", type=parse_budgets, default=[2.0, 8.0, 30.0])
    r.add_argument("--ref-spp", help="distray=N,mitsuba=M: the references' spp (for the correction)")
    r.add_argument("--pixels", type=int, default=256 * 256)
    r.add_argument("--ref-vs-ref", type=float, help="relMSE of distray's reference against Mitsuba's")
    r.add_argument("-o", "--output", help="append the table to this file")

    a = p.parse_args()
    {"reference": cmd_reference, "render": cmd_render, "error": cmd_error, "summary": cmd_summary}[a.cmd](a)


if __name__ == "__main__":
    main()
