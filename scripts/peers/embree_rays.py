#!/usr/bin/env python3
"""Embree 4 (through the embreex binding) ray-traversal peer: a 1,048,576-triangle UV sphere.

Usage (venv from shared/PEERS.md, `pip install embreex numpy`):
  /tmp/peers/bin/python scripts/peers/embree_rays.py [--rays 1000000] [--seed 0]
      [--threads 1] [--write-dir D]

Mesh: UV sphere of radius 1 at the origin, polar axis +y, n=512 latitude bands x m=1024
longitude segments. Vertices form a regular (n+1) x m grid: ring i (0..n) is at polar angle
theta_i = pi*i/n (ring 0 = north pole (0,1,0), ring n = south pole (0,-1,0)), column j (0..m-1) at
phi_j = 2*pi*j/m, position (sin(theta) cos(phi), cos(theta), -sin(theta) sin(phi)); vertex index
i*m + j. The seam wraps (column m is column 0), so no seam vertices are duplicated. The poles are
NOT collapsed: each pole ring keeps its m vertices, all at the same point, so every cell (i, j)
gets the same two triangles
    (v[i][j], v[i+1][j], v[i+1][j+1])   and   (v[i][j], v[i+1][j+1], v[i][j+1]),
counter-clockwise seen from outside, giving exactly 2*n*m = 1,048,576 triangles and
(n+1)*m = 525,312 vertices. In the top band (i=0) the second triangle of each cell has two
coincident vertices (v[0][j] == v[0][j+1], the north pole), and in the bottom band (i=n-1) the
first one has (v[n][j] == v[n][j+1]): these 2*m = 2048 triangles have zero area (distinct indices,
coincident positions) and cannot be hit; they are kept so the count is exactly 2*512*1024.
Triangle t = 2*(i*m + j) + k, k in {0, 1}.

Rays (numpy default_rng(seed), float32): first N coherent, then N incoherent from the same
generator.
  coherent:   origin = (0,0,-3) + U(-0.01,0.01)^3, target = U(-1,1)^3
  incoherent: origin = 3 * normalize(gaussian^3) (uniform on the sphere of radius 3),
              target = U(-1,1)^3
  direction = normalize(target - origin).
--write-dir D writes D/sphere.ply (binary_little_endian, float x y z, face list uchar int
vertex_indices) and D/rays_coherent.bin, D/rays_incoherent.bin (raw little-endian float32,
6 per ray: ox oy oz dx dy dz, no header).

Threads: embreex creates its device with rtcNewDevice(NULL) (no config string), so the binding
cannot set Embree's thread count. Its run() is a serial loop of rtcIntersect1 on the calling
thread, so traversal is single-threaded anyway; only the BVH build (the scene commit) uses TBB
threads. --threads 1 (default) pins this process to one CPU with sched_setaffinity before
embreex/TBB load, so TBB's default arena has one thread and the build runs on one core.
--threads 0 leaves the affinity alone (all cores).

Build: embreex commits the scene (rtcCommitScene = BVH build) lazily inside the first
scene.run(); the script triggers it with a 1-ray run() and times that as build_seconds (the mesh
upload in TriangleMesh(...) is timed separately and printed to stderr only). Traversal time is
one scene.run(origins, dirs) over all N rays of a kind (it includes the binding's own per-ray
Python/Cython overhead and the allocation of its result array).

stdout: one JSON line per kind:
  {"renderer":"embree","kind":"coherent","rays":N,"seconds":...,"rays_per_second":...,
   "hits":count_of_hits,"build_seconds":...}
"""
import argparse
import json
import os
import sys
import time

import numpy as np

N_LAT, N_LON = 512, 1024


def uv_sphere(n=N_LAT, m=N_LON):
    theta = np.pi * np.arange(n + 1) / n
    phi = 2.0 * np.pi * np.arange(m) / m
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    sp, cp = np.sin(phi)[None, :], np.cos(phi)[None, :]
    V = np.stack([st * cp, np.broadcast_to(ct, (n + 1, m)), -st * sp], axis=-1)
    V[0] = (0.0, 1.0, 0.0)   # exact poles (sin(pi) is not exactly 0 in floating point)
    V[n] = (0.0, -1.0, 0.0)
    V = V.reshape(-1, 3).astype(np.float32)
    i = np.arange(n)[:, None]
    j = np.arange(m)[None, :]
    a = i * m + j                  # v[i][j]
    b = (i + 1) * m + j            # v[i+1][j]
    c = (i + 1) * m + (j + 1) % m  # v[i+1][j+1]
    d = i * m + (j + 1) % m        # v[i][j+1]
    F = np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=2)  # (n, m, 2, 3)
    F = F.reshape(-1, 3).astype(np.int32)
    assert F.shape[0] == 2 * n * m
    return V, F


def check_winding(V, F):
    p0, p1, p2 = V[F[:, 0]].astype(np.float64), V[F[:, 1]], V[F[:, 2]]
    ng = np.cross(p1 - p0, p2 - p0)
    area2 = np.linalg.norm(ng, axis=1)
    outward = np.einsum("ij,ij->i", ng, (p0 + p1 + p2) / 3.0)
    deg = area2 < 1e-12
    assert np.all(outward[~deg] > 0), "inward-facing triangle"
    return int(deg.sum())


def make_rays(rng, n):
    o = np.array([0.0, 0.0, -3.0]) + rng.uniform(-0.01, 0.01, (n, 3))
    t = rng.uniform(-1.0, 1.0, (n, 3))
    coherent = (o, t)
    g = rng.standard_normal((n, 3))
    o2 = 3.0 * g / np.linalg.norm(g, axis=1, keepdims=True)
    t2 = rng.uniform(-1.0, 1.0, (n, 3))
    out = {}
    for kind, (org, tgt) in (("coherent", coherent), ("incoherent", (o2, t2))):
        dirs = tgt - org
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        out[kind] = (np.ascontiguousarray(org, np.float32), np.ascontiguousarray(dirs, np.float32))
    return out


def write_ply(path, V, F):
    hdr = ("ply\nformat binary_little_endian 1.0\n"
           "comment UV sphere r=1, 512 latitude bands x 1024 longitude segments, polar axis +y\n"
           f"element vertex {len(V)}\nproperty float x\nproperty float y\nproperty float z\n"
           f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    face = np.zeros(len(F), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face["n"] = 3
    face["v"] = F
    with open(path, "wb") as fh:
        fh.write(hdr.encode("ascii"))
        fh.write(V.astype("<f4").tobytes())
        fh.write(face.tobytes())


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rays", type=int, default=1_000_000, help="rays per kind")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1,
                   help="1: pin to one CPU (TBB build on one thread); 0: no restriction")
    p.add_argument("--write-dir", default=None)
    a = p.parse_args()

    if a.threads == 1:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    elif a.threads != 0:
        p.error("--threads must be 1 or 0 (the binding offers no other control)")

    V, F = uv_sphere()
    ndeg = check_winding(V, F)
    rays = make_rays(np.random.default_rng(a.seed), a.rays)
    print(f"mesh: {len(V)} vertices, {len(F)} triangles ({ndeg} zero-area at the poles); "
          f"cpus allowed: {sorted(os.sched_getaffinity(0))}", file=sys.stderr)

    if a.write_dir:
        os.makedirs(a.write_dir, exist_ok=True)
        write_ply(os.path.join(a.write_dir, "sphere.ply"), V, F)
        for kind, (o, d) in rays.items():
            np.concatenate([o, d], axis=1).astype("<f4").tofile(
                os.path.join(a.write_dir, f"rays_{kind}.bin"))

    from embreex import rtcore_scene, mesh_construction  # after the affinity is set (TBB)

    scene = rtcore_scene.EmbreeScene()
    t0 = time.perf_counter()
    mesh = mesh_construction.TriangleMesh(scene, V, F)  # noqa: F841 (keeps the geometry alive)
    t_upload = time.perf_counter() - t0
    probe_o = np.array([[0.0, 0.0, -3.0]], np.float32)
    probe_d = np.array([[0.0, 0.0, 1.0]], np.float32)
    c0 = os.times()
    t0 = time.perf_counter()
    probe = scene.run(probe_o, probe_d)  # first run(): rtcCommitScene builds the BVH
    build = time.perf_counter() - t0
    c1 = os.times()
    assert scene.is_committed and probe[0] >= 0
    print(f"mesh upload {t_upload:.3f} s; build {build:.3f} s wall, "
          f"{(c1.user - c0.user) + (c1.system - c0.system):.2f} s cpu; "
          f"threads in process: {len(os.listdir('/proc/self/task'))}", file=sys.stderr)

    for kind, (o, d) in rays.items():
        c0 = os.times()
        t0 = time.perf_counter()
        ids = scene.run(o, d)
        dt = time.perf_counter() - t0
        c1 = os.times()
        print(f"{kind}: {dt:.3f} s wall, {(c1.user - c0.user) + (c1.system - c0.system):.2f} s cpu",
              file=sys.stderr)
        rec = {"renderer": "embree", "kind": kind, "rays": len(o), "seconds": round(dt, 4),
               "rays_per_second": len(o) / dt, "hits": int((ids >= 0).sum()),
               "build_seconds": round(build, 4)}
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
