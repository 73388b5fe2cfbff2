#!/usr/bin/env python3
"""Render Mitsuba 3's built-in Cornell box (mi.cornell_box()) as distray's peer/reference.

Scene: mi.cornell_box() unchanged except film.rfilter = {'type': 'box'} and the integrator set to
{'type': 'path', 'max_depth': 8} (rr_depth is left at Mitsuba's default, 5). 256x256, linear RGB.

Usage (venv from shared/PEERS.md):
  /tmp/peers/bin/python scripts/peers/mitsuba_cornell.py --variant llvm_ad_rgb --spp 256 \
      --seed 0 [--threads 2] -o out.exr
  # golden reference: K independent renders of spp/K each; writes their mean to -o and the
  # per-pixel variance of that mean (sample variance across the K renders / K) to --var-out
  /tmp/peers/bin/python scripts/peers/mitsuba_cornell.py --variant llvm_ad_rgb --spp 8192 \
      --splits 8 --seed 0 -o tests/data/cornell_mitsuba.exr \
      --var-out tests/data/cornell_mitsuba_var.exr --png /tmp/peers/cornell_mitsuba.png

Timing covers only mi.render(...) plus forcing the result to host memory (np.array(img)); with
--splits K it is the sum over the K renders. Before the timed render(s) one tiny warm-up render
(1 spp, or 3 spp when the per-render spp is not a power of two) runs untimed, so Dr.Jit's kernel
compilation (or disk-cache load) is not timed: in Mitsuba 3.9.1 / Dr.Jit 1.5.0 the path kernel is
the same for every power-of-two spp and the same for every other spp, but differs between the two
classes, so a 1-spp warm-up alone would NOT warm up e.g. a 96-spp render.

stdout gets exactly one JSON line:
  {"renderer":"mitsuba","variant":...,"spp":...,"seconds":...,"samples_per_second":...,
   "width":256,"height":256}
with samples_per_second = 256*256*spp/seconds (spp = the total over all splits). Everything the
libraries print while running is sent to stderr.
"""
import argparse
import json
import os
import sys
import time

# Dr.Jit's LLVM backend needs LLVM >= 16 (Debian 12's default is 15): apt-get install libllvm19.
os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")

W = H = 256


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--variant", choices=["llvm_ad_rgb", "scalar_rgb"], default="llvm_ad_rgb")
    p.add_argument("--spp", type=int, required=True, help="total samples per pixel")
    p.add_argument("--seed", type=int, default=0,
                   help="mi.render seed; with --splits K the renders use seed, seed+1, ..., seed+K-1")
    p.add_argument("--threads", type=int, default=None,
                   help="CPU threads (dr.set_thread_count; the calling thread counts as one). "
                        "Default: Dr.Jit's default (all cores).")
    p.add_argument("--splits", type=int, default=1,
                   help="K independent renders of spp/K each; the output is their mean")
    p.add_argument("--var-out", default=None,
                   help="with --splits K>=2: write per-pixel variance of the mean "
                        "(sample variance across the K renders, ddof=1, divided by K)")
    p.add_argument("--png", default=None, help="also write an sRGB 8-bit PNG preview here")
    p.add_argument("-o", "--output", required=True, help="output EXR (linear RGB float32)")
    a = p.parse_args()
    if a.spp < 1 or a.splits < 1 or a.spp % a.splits:
        p.error("--spp must be a positive multiple of --splits")
    if a.var_out and a.splits < 2:
        p.error("--var-out needs --splits >= 2")
    return a


def write_exr(mi, np, path, arr):
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    assert arr.shape == (H, W, 3), arr.shape
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    mi.Bitmap(arr, pixel_format=mi.Bitmap.PixelFormat.RGB).write(path)


def main():
    a = parse_args()
    # Keep stdout for the single JSON line: route anything the libraries print (Mitsuba's C++
    # logger writes to stdout) to stderr until the end.
    sys.stdout.flush()
    real_stdout = os.dup(1)
    os.dup2(2, 1)

    import numpy as np
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(a.variant)
    mi.set_log_level(mi.LogLevel.Warn)
    default_threads = dr.thread_count()
    if a.threads is not None:
        # Dr.Jit's nanothread pool: used by the LLVM backend and by Mitsuba's scalar render loop.
        dr.set_thread_count(a.threads)

    d = mi.cornell_box()
    d["sensor"]["film"]["rfilter"] = {"type": "box"}
    d["integrator"] = {"type": "path", "max_depth": 8}  # rr_depth: Mitsuba default (5)
    scene = mi.load_dict(d)
    assert tuple(scene.sensors()[0].film().size()) == (W, H)

    spp_each = a.spp // a.splits
    warm_spp = 1 if (spp_each & (spp_each - 1)) == 0 else 3
    np.array(mi.render(scene, spp=warm_spp, seed=2**31 - 1))  # untimed JIT warm-up

    seconds = 0.0
    acc = np.zeros((H, W, 3), np.float64)
    acc2 = np.zeros((H, W, 3), np.float64)
    for k in range(a.splits):
        t0 = time.perf_counter()
        img = mi.render(scene, spp=spp_each, seed=a.seed + k)
        arr = np.array(img)  # forces evaluation (llvm variants are lazy)
        dt = time.perf_counter() - t0
        seconds += dt
        arr = arr.astype(np.float64)
        acc += arr
        acc2 += arr * arr
        if a.splits > 1:
            print(f"split {k + 1}/{a.splits}: seed {a.seed + k}, {spp_each} spp, {dt:.2f} s",
                  file=sys.stderr, flush=True)

    # Mitsuba 3.9.1's EXR writer runs OpenEXR's tasks on the same thread pool and deadlocks in
    # Bitmap.write() when it has no worker threads (--threads 1), so restore it before writing.
    dr.set_thread_count(max(default_threads, 2))

    K = a.splits
    mean = acc / K
    write_exr(mi, np, a.output, mean)
    if a.var_out:
        var = np.maximum(acc2 - K * mean * mean, 0.0) / (K - 1)  # sample variance across renders
        write_exr(mi, np, a.var_out, var / K)                     # variance of the mean
    if a.png:
        bmp = mi.Bitmap(np.ascontiguousarray(mean, dtype=np.float32),
                        pixel_format=mi.Bitmap.PixelFormat.RGB)
        bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True).write(a.png)

    rec = {"renderer": "mitsuba", "variant": a.variant, "spp": a.spp,
           "seconds": round(seconds, 4),
           "samples_per_second": W * H * a.spp / seconds,
           "width": W, "height": H}
    sys.stdout.flush()
    os.dup2(real_stdout, 1)
    print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
