#!/usr/bin/env python3
"""Generates the seed scenes' assets in `scenes/assets/seed/`.

Usage (from anywhere; paths are relative to the repository root, found from this file):

    python3 scripts/gen_assets.py            # (re)writes every asset, one line per file
    python3 scripts/gen_assets.py --out DIR  # writes them into DIR instead
    python3 scripts/gen_assets.py --check    # regenerates into a temporary directory and
                                             # compares with the committed files (exit 1 if
                                             # any differs or is missing)

`--check` compares PNGs by their decoded pixels (size, colour type, bit depth and every
sample; so a different zlib build cannot make it fail), every other file byte for byte.

Everything is a pure function of this code: Python 3's standard library only, no `random`
module. Randomness comes from `mix64` (the splitmix64 finaliser) on integers; the value noise
reads a 256 x 256 table of such hashes. Floating point is IEEE double throughout and each
output is rounded once (8-bit texels, float32 PLY values, 6 decimals in the OBJ), so the
output is the same on any machine. A full run takes a few seconds on one core.

Conventions (those of the renderer, `docs/scene-format.md`):

- Texture coordinates: u = 0 is the image's left column, v = 0 its BOTTOM row (the OBJ/PLY
  convention), so image row 0 is v = 1.
- Colour images (`crate wood.png`, `bricks.png`, `tiles.png`) are sRGB-encoded 8-bit RGB: the
  colours below are chosen directly in sRGB.
- Height maps (`*_height.png`) are data: grey RGB, 0 = low, 255 = high, read as linear.
- Normal maps (`*_normal.png`) are tangent-space, OpenGL-style: texel = 0.5 n + 0.5 in the
  frame (T = dp/du, B = N x T, N): +x towards increasing u (right in the image), +y towards
  increasing v (UP in the image, towards row 0), +z out of the surface; flat is
  (128, 128, 255). They come from a height field h by central differences,
  n ~ (-s dh/du, -s dh/dv, 1) normalised, where dh/dv is the row above minus the row below
  (the image is stored top row first). Differences wrap around the edges of tileable maps.
- PNGs are 8-bit RGB (colour type 2), filter type 0 on every row, zlib level 9.

Assets:

- `cube.obj` + `cube.mtl`: a rounded cube in [-1, 1]^3 of exactly 2,700 triangles: 6 faces,
  each a 15 x 15 grid of quads (2 triangles each) with its own 16 x 16 vertices and UVs in
  [0, 1]^2 across the face. Grid point q on the cube -> inner = clamp(q, -0.75, 0.75),
  position = inner + 0.25 normalize(q - inner), normal = normalize(q - inner) (corner and
  edge radius 0.25). Side faces have v up (+y) and u to the right seen from outside, so the
  texture is upright and unmirrored; the top face has v towards -z, the bottom v towards +z.
  Counter-clockwise seen from outside (checked). Material `crate`: Kd 1, map_Kd
  `crate wood.png` (the space in the name is on purpose: the MTL parser takes the rest of
  the line).
- `crate wood.png` 256 x 256: a crate face: a dark frame ~12% wide (31 px), four horizontal
  planks inside and a diagonal brace from the bottom-left to the top-right corner (so a
  mirrored mapping shows), wood grain from warped rings and streaks, nails. Not tileable.
- `bricks.png` 512 x 512: running bond, 8 courses of 4 bricks (128 x 64 px), alternate
  courses offset by half a brick, light grey mortar ~5% of the brick height (a joint 3.2 px
  wide), each brick's colour from a hash, fine noise, edges slightly darker. Tiles.
- `bricks_height.png` 512 x 512: the bricks' height field as grey: mortar 0-0.06 (rough),
  bricks rising to ~0.9 (1 minus up to 0.24 of grain, pits and waves) through smoothstep
  bevels 4 px wide. Tiles.
- `bricks_normal.png` 512 x 512: the normal map of that height field, s = 2.25 (height
  per texel): the bevels tilt the normal by up to ~37 degrees, the faces' noise by ~3
  (median) to ~6 (75th percentile). Tiles.
- `tiles.png` 512 x 512: 4 x 4 floor tiles (128 px) in a checkerboard of cream and slate
  marble (veins from turbulent sine stripes, a different direction per tile), thin dark grout
  (3 px). Tiles.
- `dents_normal.png` 512 x 256: an equirectangular normal map for a sphere (u = phi / 2 pi
  around, v pole to pole) of hammered metal: 300 round dents hash-placed uniformly on the
  sphere (angular radius 0.07-0.2 rad, overlapping; the surface is the deepest dent), each a
  smooth cap depression of depth ~10% of its radius, (1 - rho^2)^2 in the chord distance rho
  from its centre over its radius. The dents are round on the sphere, not in the map (so
  they stretch towards the poles in the image) and wrap in u. The differences are taken in
  arc length on the unit sphere (sin(theta) 2 pi / 512 per texel in u, pi / 256 in v; one
  sided at the top and bottom rows), with s = 2 (twice the true slope of those dents on a
  sphere whose frame follows the convention above): tilts up to ~22 degrees.
- `dimples_height.png` 512 x 256: an equirectangular golf-ball height map (grey; 1 outside
  the dimples, 0 at their centres: a parabolic bowl rho^2 whose rim is rounded off over the
  outer 20% of the radius): 18 rings of dimples at latitudes k pi / 17 (a dimple at each
  pole), as many per ring as fit at spacing 0.213 rad, alternate rings offset by half a
  step, 318 in all; dimple radius 0.44 of the spacing, round on the sphere (so they stretch
  towards the poles in the image). Wraps in u.
- `knot.ply`: a (2, 3) torus knot tube, binary little-endian PLY with float x y z nx ny nz
  and uchar/int triangle lists: 1024 segments along the curve x 100 around the tube =
  102,400 vertices and 204,800 triangles, closed in both directions. Curve
  ((2 + cos 3t) cos 2t, (2 + cos 3t) sin 2t, sin 3t) / 3.2, tube radius 0.12 (fits in
  about [-1.06, 1.06] x [-1.06, 1.06] x [-0.44, 0.44]). The tube's frame is rotation
  minimising (double reflection, Wang et al. 2008) with its closing twist spread evenly
  along the curve, so there is no seam. Normals are the outward unit tube normals; the
  triangles are counter-clockwise seen from outside (checked), and the tube does not touch
  itself (checked).
- `bunny.ply` + `LICENSE-trimesh.md`: copied unchanged from `../shared/models/` (the trimesh
  project's models, MIT licence); `--check` compares them with the source, or, when the
  source is absent, with the SHA-256 recorded below.

`README.md` in the same folder is written by hand (it names the scenes using the assets) and
is neither written nor checked by this script.
"""

import argparse
import hashlib
import math
import os
import shutil
import struct
import sys
import tempfile
import zlib

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "scenes", "assets", "seed")

# The copied files and their SHA-256 (so `--check` verifies them without the source).
COPIED = {
    "bunny.ply": "8faa052bb08cf1625eec97b6508baceee11eec9cf28f83f6a9d4547ab15d7761",
    "LICENSE-trimesh.md": "fe27b5ef8710676cc85255da28a32f394e2ef3f4ce47075a1c732a9ea1d7bd03",
}
SOURCE_DIRS = [
    os.path.join(REPO, "..", "shared", "models"),
    "/work/shared/models",
]

M64 = (1 << 64) - 1


# ---------------------------------------------------------------------------------------
# Hashing and noise


def mix64(z):
    """splitmix64: a 64-bit integer hash."""
    z = (z + 0x9E3779B97F4A7C15) & M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return z ^ (z >> 31)


def hash_ints(*xs):
    h = 0x243F6A8885A308D3
    for x in xs:
        h = mix64(h ^ (x & M64))
    return h


def hash01(*xs):
    """A uniform number in [0, 1) from integers."""
    return (hash_ints(*xs) >> 11) * (1.0 / (1 << 53))


_TABLE = [hash01(0x5EED, i) for i in range(256 * 256)]


def vnoise(x, y, px, py, seed):
    """Value noise in [0, 1], smooth (C1), with lattice period (px, py) cells (so images that
    span whole periods tile); `seed` picks an offset into the hash table."""
    ix = math.floor(x)
    iy = math.floor(y)
    fx = x - ix
    fy = y - iy
    ox = (seed * 97 + 13) & 255
    oy = (seed * 61 + 71) & 255
    x0 = (ix % px + ox) & 255
    x1 = ((ix + 1) % px + ox) & 255
    y0 = ((iy % py + oy) & 255) << 8
    y1 = (((iy + 1) % py + oy) & 255) << 8
    sx = fx * fx * (3.0 - 2.0 * fx)
    sy = fy * fy * (3.0 - 2.0 * fy)
    t = _TABLE
    a = t[y0 + x0]
    b = t[y0 + x1]
    c = t[y1 + x0]
    d = t[y1 + x1]
    return a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy


def fbm(x, y, px, py, octaves, seed):
    """Fractal sum of value noise, normalised to [0, 1]; each octave doubles the frequency and
    the period (so it tiles like the first octave)."""
    total = 0.0
    amp = 1.0
    norm = 0.0
    for o in range(octaves):
        total += amp * vnoise(x, y, px, py, seed + o)
        norm += amp
        amp *= 0.5
        x *= 2.0
        y *= 2.0
        px *= 2
        py *= 2
    return total / norm


def smoothstep(e0, e1, x):
    t = (x - e0) / (e1 - e0)
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    return t * t * (3.0 - 2.0 * t)


def lerp(a, b, t):
    return a + (b - a) * t


def mix3(a, b, t):
    return (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t)


# ---------------------------------------------------------------------------------------
# PNG


def _to8(values):
    return bytes(min(255, max(0, int(v * 255.0 + 0.5))) for v in values)


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_bytes(w, h, rgb):
    """An 8-bit RGB PNG (filter 0 on every row, zlib level 9) from w*h*3 bytes, top row first."""
    assert len(rgb) == w * h * 3
    stride = w * 3
    raw = bytearray()
    for y in range(h):
        raw.append(0)
        raw += rgb[y * stride:(y + 1) * stride]
    return (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + _chunk(b"IDAT", zlib.compress(bytes(raw), 9))
        + _chunk(b"IEND", b"")
    )


def rgb_png(w, h, r, g, b):
    """A PNG from three lists of floats in [0, 1] (row-major, top row first)."""
    data = bytearray(w * h * 3)
    data[0::3] = _to8(r)
    data[1::3] = _to8(g)
    data[2::3] = _to8(b)
    return png_bytes(w, h, data)


def grey_png(w, h, values):
    g = _to8(values)
    data = bytearray(w * h * 3)
    data[0::3] = g
    data[1::3] = g
    data[2::3] = g
    return png_bytes(w, h, data)


def decode_png(data):
    """(width, height, colour type, bit depth, pixel bytes) of a PNG written with filter 0, or
    raises ValueError saying why it cannot."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos = 8
    ihdr = None
    idat = bytearray()
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    if ihdr is None:
        raise ValueError("no IHDR")
    w, h, depth, ctype, _comp, _filt, interlace = ihdr
    if depth != 8 or ctype != 2 or interlace != 0:
        return w, h, ctype, depth, b""
    raw = zlib.decompress(bytes(idat))
    stride = w * 3
    if len(raw) != h * (stride + 1):
        raise ValueError("wrong amount of image data")
    pixels = bytearray()
    for y in range(h):
        row = y * (stride + 1)
        if raw[row] != 0:
            raise ValueError(f"row {y} uses filter {raw[row]} (this script writes 0)")
        pixels += raw[row + 1:row + 1 + stride]
    return w, h, ctype, depth, bytes(pixels)


# ---------------------------------------------------------------------------------------
# Normal maps


def normal_map_png(w, h, height, s, wrap_v=True, du_row=None, dv=1.0):
    """A tangent-space normal map (see the module docstring) from a height field (row-major,
    top row first). Differences are per texel unless `du_row[y]` (the u step of a texel on row
    y) and `dv` (the v step) give the distances; u always wraps, v wraps when `wrap_v`, else
    the top and bottom rows use one-sided differences."""
    r = [0.0] * (w * h)
    g = [0.0] * (w * h)
    b = [0.0] * (w * h)
    for y in range(h):
        if wrap_v:
            up, down, span = (y - 1) % h, (y + 1) % h, 2.0
        else:
            up, down = max(y - 1, 0), min(y + 1, h - 1)
            span = float(down - up)
        span *= dv
        du = 2.0 * (du_row[y] if du_row is not None else 1.0)
        row, rup, rdn = y * w, up * w, down * w
        for x in range(w):
            dhdu = (height[row + (x + 1) % w] - height[row + (x - 1) % w]) / du
            dhdv = (height[rup + x] - height[rdn + x]) / span  # above minus below: +v is up
            nx = -s * dhdu
            ny = -s * dhdv
            inv = 1.0 / math.sqrt(nx * nx + ny * ny + 1.0)
            i = row + x
            r[i] = 0.5 * nx * inv + 0.5
            g[i] = 0.5 * ny * inv + 0.5
            b[i] = 0.5 * inv + 0.5
    return rgb_png(w, h, r, g, b)


# ---------------------------------------------------------------------------------------
# Textures


def crate_png():
    n = 256
    border = 31  # ~12%
    lo, hi = border, n - border
    plank_h = (hi - lo) / 4.0
    brace_half = 14.0
    nails = []
    for cx in (border * 0.5, n - border * 0.5):
        for cy in (border * 0.5, n - border * 0.5):
            nails.append((cx, cy))
    for (cx, cy) in ((lo + 9.0, hi - 9.0), (hi - 9.0, lo + 9.0)):  # the brace's ends
        nails.append((cx, cy))
    frame_col = (0.40, 0.25, 0.12)
    plank_col = (0.66, 0.46, 0.26)
    ring_col = (0.36, 0.21, 0.09)
    rs, gs, bs = [], [], []
    s2 = math.sqrt(0.5)
    for y in range(n):
        yy = y + 0.5
        for x in range(n):
            xx = x + 0.5
            # Which board, the coordinates along (a) and across (c) its grain, the distance
            # to its nearest edge (for the dark seams) and its id.
            dbrace = abs(xx + yy - n) * s2
            inside = lo <= xx < hi and lo <= yy < hi
            if inside and dbrace < brace_half:
                board = 10
                a = (xx - yy) * s2
                c = (xx + yy - n) * s2
                edge = brace_half - dbrace
                base = plank_col
                shade = 1.0
            elif inside:
                k = int((yy - lo) / plank_h)
                board = 1 + k
                a, c = xx, yy
                edge = min(yy - lo - k * plank_h, lo + (k + 1) * plank_h - yy, xx - lo, hi - xx)
                base = plank_col
                # The brace's shadow on the planks (lit from the top left).
                shade = 1.0 - 0.35 * (1.0 - smoothstep(0.0, 5.0, dbrace - brace_half)) * (
                    1.0 if xx + yy > n else 0.0
                )
            else:
                if yy < lo or yy >= hi:
                    board = 20 if yy < lo else 21
                    a, c = xx, yy
                    edge = min(yy, lo - yy) if yy < lo else min(yy - hi, n - yy)
                    edge = min(edge, xx, n - xx)
                else:
                    board = 22 if xx < lo else 23
                    a, c = yy, xx
                    edge = min(xx, lo - xx) if xx < lo else min(xx - hi, n - xx)
                    edge = min(edge, yy - lo, hi - yy)
                base = frame_col
                shade = 1.0
            tint = 0.88 + 0.24 * hash01(7, board)
            off = 40.0 * hash01(8, board)
            # Rings: stripes across the grain, warped by noise along it.
            warp = fbm(a / 48.0 + off, c / 12.0, 256, 256, 3, 3)
            g = c * 0.22 + 4.0 * warp + off
            ring = 0.5 + 0.5 * math.cos(2.0 * math.pi * g)
            ring = ring ** 6
            streak = vnoise(a / 24.0 + off, c / 1.3, 256, 256, 11)
            col = mix3(base, ring_col, 0.45 * ring)
            f = tint * shade * (0.82 + 0.3 * streak)
            # Dark seams between boards, softened over ~1.5 px.
            f *= 0.35 + 0.65 * smoothstep(0.0, 1.8, edge)
            for (nx, ny) in nails:
                d = math.hypot(xx - nx, yy - ny)
                if d < 3.5:
                    f = 0.25 + 0.35 * smoothstep(1.0, 3.5, d) if d > 1.0 else 0.55
                    col = (0.45, 0.43, 0.40)
            rs.append(col[0] * f)
            gs.append(col[1] * f)
            bs.append(col[2] * f)
    return rgb_png(n, n, rs, gs, bs)


BRICK_N = 512
BRICK_H = 64  # 8 courses
BRICK_W = 128  # 4 bricks a course
MORTAR_HALF = 1.6  # a 3.2 px joint: 5% of the brick height
BEVEL = 4.0


def brick_fields():
    """Per texel: (course, brick index, distance into the brick from its edge), row-major."""
    n = BRICK_N
    out = []
    for y in range(n):
        yy = y + 0.5
        course = int(yy // BRICK_H)
        dy = abs((yy + BRICK_H / 2) % BRICK_H - BRICK_H / 2)
        offset = (BRICK_W // 2) * (course % 2)
        for x in range(n):
            xs = x + 0.5 - offset
            idx = int(xs // BRICK_W) % (n // BRICK_W)
            dx = abs((xs + BRICK_W / 2) % BRICK_W - BRICK_W / 2)
            out.append((course, idx, min(dx, dy) - MORTAR_HALF))
    return out


def bricks_height(fields):
    n = BRICK_N
    h = []
    for y in range(n):
        for x in range(n):
            _c, _i, e = fields[y * n + x]
            fx, fy = x / 64.0, y / 64.0  # 8 lattice cells across: tiles
            rough = 0.06 * fbm(fx * 4.0, fy * 4.0, 32, 32, 3, 21)  # mortar: 16 to 4 px
            if e <= 0.0:
                h.append(rough)
            else:
                # Brick faces: grainy (2 px), pitted (8 px) and gently wavy (64 to 16 px).
                face = (1.0 - 0.12 * vnoise(x * 0.5, y * 0.5, 256, 256, 31)
                        - 0.08 * vnoise(fx * 8.0, fy * 8.0, 64, 64, 33) - 0.04 * fbm(fx, fy, 8, 8, 3, 35))
                t = smoothstep(0.0, BEVEL, e)
                h.append(rough * (1.0 - t) + face * t)
    return h


def bricks_png(fields):
    n = BRICK_N
    mortar = (0.74, 0.72, 0.68)
    rs, gs, bs = [], [], []
    cache = {}
    for y in range(n):
        for x in range(n):
            course, idx, e = fields[y * n + x]
            key = (course, idx)
            if key not in cache:
                t = hash01(1, course, idx)
                u = hash01(2, course, idx)
                red = 0.52 + 0.18 * t
                cache[key] = (red, red * (0.36 + 0.12 * u), red * (0.26 + 0.08 * u) + 0.02 * t)
            brick = cache[key]
            fx, fy = x / 64.0, y / 64.0
            fine = fbm(fx * 4.0, fy * 4.0, 32, 32, 3, 41)
            blot = fbm(fx, fy, 8, 8, 3, 51)
            grit = vnoise(x * 0.5, y * 0.5, 256, 256, 45)  # 2 px
            bf = (0.80 + 0.35 * fine) * (0.88 + 0.2 * blot) * (0.92 + 0.16 * grit)
            bf *= 0.8 + 0.2 * smoothstep(0.0, BEVEL, e)
            bcol = (brick[0] * bf, brick[1] * bf, brick[2] * bf)
            mf = (0.9 + 0.15 * fine) * (0.94 + 0.12 * grit)
            mcol = (mortar[0] * mf, mortar[1] * mf, mortar[2] * mf)
            col = mix3(mcol, bcol, min(1.0, max(0.0, e + 0.5)))  # antialiased edge
            rs.append(col[0])
            gs.append(col[1])
            bs.append(col[2])
    return rgb_png(n, n, rs, gs, bs)


def tiles_png():
    n = 512
    tile = 128
    grout_half = 1.5
    cream = (0.92, 0.88, 0.79)
    cream_vein = (0.55, 0.50, 0.45)
    slate = (0.30, 0.34, 0.39)
    slate_vein = (0.78, 0.80, 0.82)
    grout = (0.17, 0.16, 0.15)
    rs, gs, bs = [], [], []
    for y in range(n):
        yy = y + 0.5
        ty = int(yy // tile)
        dy = abs((yy + tile / 2) % tile - tile / 2)
        for x in range(n):
            xx = x + 0.5
            tx = int(xx // tile)
            dx = abs((xx + tile / 2) % tile - tile / 2)
            e = min(dx, dy) - grout_half
            ang = math.pi * hash01(3, tx, ty)
            phase = hash01(4, tx, ty)
            fx, fy = xx / 64.0, yy / 64.0
            turb = fbm(fx, fy, 8, 8, 5, 61)
            m = math.sin(2.0 * math.pi * ((xx * math.cos(ang) + yy * math.sin(ang)) / 90.0 + phase) + 7.0 * turb)
            vein = (1.0 - abs(m)) ** 7
            cloud = fbm(fx * 0.5 + 3.0, fy * 0.5, 4, 4, 3, 71)
            if (tx + ty) % 2 == 0:
                col = mix3(cream, cream_vein, 0.6 * vein)
                f = 0.93 + 0.12 * cloud
            else:
                col = mix3(slate, slate_vein, 0.45 * vein)
                f = 0.85 + 0.25 * cloud
            # A faint darkening at the tile's rim, then the grout (antialiased).
            f *= 0.9 + 0.1 * smoothstep(0.0, 3.0, e)
            col = (col[0] * f, col[1] * f, col[2] * f)
            col = mix3(grout, col, min(1.0, max(0.0, e + 0.5)))
            rs.append(col[0])
            gs.append(col[1])
            bs.append(col[2])
    return rgb_png(n, n, rs, gs, bs)


def sphere_rows(w, h):
    """Per row: (sin theta, cos theta), per column (cos phi, sin phi), for an equirectangular
    map with v = theta / pi (row 0 is v = 1) and u = phi / 2 pi."""
    rows = []
    for y in range(h):
        theta = math.pi * (1.0 - (y + 0.5) / h)
        rows.append((math.sin(theta), math.cos(theta)))
    cols = []
    for x in range(w):
        phi = 2.0 * math.pi * (x + 0.5) / w
        cols.append((math.cos(phi), math.sin(phi)))
    return rows, cols


def dents_normal_png():
    w, h = 512, 256
    rows, cols = sphere_rows(w, h)
    height = [0.0] * (w * h)
    for k in range(300):
        z = 2.0 * hash01(5, k, 0) - 1.0
        phic = 2.0 * math.pi * hash01(5, k, 1)
        rad = 0.07 + 0.13 * hash01(5, k, 2) ** 1.5
        depth = rad * (0.07 + 0.06 * hash01(5, k, 3))
        st = math.sqrt(max(0.0, 1.0 - z * z))
        cx, cy, cz = st * math.cos(phic), st * math.sin(phic), z
        cosr = math.cos(rad)
        inv_chord2 = 1.0 / (1.0 - cosr)
        thetac = math.acos(z)
        # Rows within the dent's latitude band (row = h (1 - theta / pi) - 0.5).
        ylo = max(0, int(math.floor(h * (1.0 - (thetac + rad) / math.pi) - 0.5)))
        yhi = min(h - 1, int(math.ceil(h * (1.0 - (thetac - rad) / math.pi) - 0.5)))
        for y in range(ylo, yhi + 1):
            sty, cty = rows[y]
            denom = sty * st
            lim = (cosr - cty * cz) / denom if denom > 1e-12 else 2.0
            if lim >= 1.0:
                continue
            if lim <= -1.0:
                xs = range(w)
            else:
                dphi = math.acos(lim)
                xlo = int(math.floor((phic - dphi) / (2.0 * math.pi) * w - 0.5)) - 1
                xhi = int(math.ceil((phic + dphi) / (2.0 * math.pi) * w - 0.5)) + 1
                xs = range(xlo, xhi + 1) if xhi - xlo + 1 < w else range(w)
            base = y * w
            for xr in xs:
                x = xr % w
                cp, sp = cols[x]
                dot = sty * cp * cx + sty * sp * cy + cty * cz
                rho2 = (1.0 - dot) * inv_chord2
                if rho2 < 1.0:
                    t = 1.0 - rho2
                    val = -depth * t * t
                    if val < height[base + x]:
                        height[base + x] = val
    du_row = [sty * 2.0 * math.pi / w for (sty, _c) in rows]
    return normal_map_png(w, h, height, 2.0, wrap_v=False, du_row=du_row, dv=math.pi / h)


def dimple_layout():
    """The dimples: a list of rings (theta, count, phi offset) and the dimple radius (rad)."""
    nrings = 17  # intervals between the poles: 18 rings counting both poles
    ring_step = math.pi / nrings
    spacing = ring_step / 0.866  # ~hexagonal packing: rings closer than the spacing
    radius = 0.44 * spacing
    rings = []
    for k in range(nrings + 1):
        theta = k * ring_step
        count = max(1, int(round(2.0 * math.pi * math.sin(theta) / spacing)))
        offset = (0.5 * 2.0 * math.pi / count) * (k % 2)
        rings.append((theta, count, offset))
    return rings, ring_step, radius


def dimples_height_png():
    w, h = 512, 256
    rings, ring_step, radius = dimple_layout()
    rows, cols = sphere_rows(w, h)
    inv_chord2 = 1.0 / (1.0 - math.cos(radius))
    out = []
    for y in range(h):
        sty, cty = rows[y]
        theta = math.atan2(sty, cty)
        k = int(round(theta / ring_step))
        thk, count, offset = rings[k]
        stk, ctk = math.sin(thk), math.cos(thk)
        step = 2.0 * math.pi / count
        for x in range(w):
            phi = 2.0 * math.pi * (x + 0.5) / w
            j = round((phi - offset) / step)
            phij = offset + j * step
            cp, sp = cols[x]
            # dot of the texel's and the dimple's unit vectors
            dot = sty * stk * (cp * math.cos(phij) + sp * math.sin(phij)) + cty * ctk
            rho2 = (1.0 - dot) * inv_chord2
            if rho2 < 1.0:
                # A bowl (parabolic, like a shallow spherical cap) with its rim rounded off
                # over the outer 20% of the radius.
                rho = math.sqrt(rho2)
                out.append(1.0 - (1.0 - rho2) * (1.0 - smoothstep(0.8, 1.0, rho)))
            else:
                out.append(1.0)
    return grey_png(w, h, out)


# ---------------------------------------------------------------------------------------
# Meshes


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(a):
    inv = 1.0 / math.sqrt(dot(a, a))
    return (a[0] * inv, a[1] * inv, a[2] * inv)


def check_outward(positions, normals, tris, what):
    for (a, b, c) in tris:
        g = cross(sub(positions[b], positions[a]), sub(positions[c], positions[a]))
        na, nb, nc = normals[a], normals[b], normals[c]
        avg = (na[0] + nb[0] + nc[0], na[1] + nb[1] + nc[1], na[2] + nb[2] + nc[2])
        if dot(g, avg) <= 0.0:
            raise AssertionError(f"{what}: triangle {(a, b, c)} is not counter-clockwise from outside")


def cube_files():
    grid = 15
    r = 0.25
    inner_max = 1.0 - r
    # (normal, u axis, v axis) with u x v = normal: upright, unmirrored from outside.
    faces = [
        ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
        ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
        ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
        ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ]
    pos, nor, uvs, tris = [], [], [], []
    for (n, a, b) in faces:
        assert cross(a, b) == n
        first = len(pos)
        for j in range(grid + 1):
            v = j / grid
            for i in range(grid + 1):
                u = i / grid
                q = tuple(n[k] + (2.0 * u - 1.0) * a[k] + (2.0 * v - 1.0) * b[k] for k in range(3))
                inner = tuple(min(inner_max, max(-inner_max, q[k])) for k in range(3))
                d = normalize(sub(q, inner))
                pos.append(tuple(inner[k] + r * d[k] for k in range(3)))
                nor.append(d)
                uvs.append((u, v))
        for j in range(grid):
            for i in range(grid):
                p00 = first + j * (grid + 1) + i
                p10, p01, p11 = p00 + 1, p00 + grid + 1, p00 + grid + 2
                tris.append((p00, p10, p11))
                tris.append((p00, p11, p01))
    assert len(tris) == 2700
    check_outward(pos, nor, tris, "cube.obj")

    def f6(x):
        s = f"{x:.6f}"
        return "0.000000" if s == "-0.000000" else s

    lines = [
        "# Rounded cube (edge radius 0.25) in [-1, 1]^3: 6 faces of 15 x 15 quads, 2,700 triangles.",
        "# Generated by scripts/gen_assets.py; each face has its own vertices and UVs in [0, 1]^2.",
        "mtllib cube.mtl",
        "o cube",
    ]
    lines += [f"v {f6(p[0])} {f6(p[1])} {f6(p[2])}" for p in pos]
    lines += [f"vt {f6(t[0])} {f6(t[1])}" for t in uvs]
    lines += [f"vn {f6(q[0])} {f6(q[1])} {f6(q[2])}" for q in nor]
    lines.append("usemtl crate")
    lines.append("s 1")
    for (a, b, c) in tris:
        a, b, c = a + 1, b + 1, c + 1
        lines.append(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")
    obj = ("\n".join(lines) + "\n").encode()
    mtl = (
        "# Generated by scripts/gen_assets.py.\n"
        "newmtl crate\n"
        "Kd 1 1 1\n"
        "map_Kd crate wood.png\n"
    ).encode()
    return obj, mtl, len(pos), len(tris)


KNOT_SEGMENTS = 1024
KNOT_SIDES = 100
KNOT_SCALE = 1.0 / 3.2
KNOT_RADIUS = 0.12


def knot_curve(t):
    s = KNOT_SCALE
    c2, s2, c3, s3 = math.cos(2 * t), math.sin(2 * t), math.cos(3 * t), math.sin(3 * t)
    p = (s * (2 + c3) * c2, s * (2 + c3) * s2, s * s3)
    d = (
        s * (-3 * s3 * c2 - 2 * (2 + c3) * s2),
        s * (-3 * s3 * s2 + 2 * (2 + c3) * c2),
        s * 3 * c3,
    )
    return p, normalize(d)


def rotate_about(r, t, ang):
    """r rotated by ang about the unit axis t (r is perpendicular to t)."""
    c, s = math.cos(ang), math.sin(ang)
    tx = cross(t, r)
    return (c * r[0] + s * tx[0], c * r[1] + s * tx[1], c * r[2] + s * tx[2])


def knot_file():
    n, m, rad = KNOT_SEGMENTS, KNOT_SIDES, KNOT_RADIUS
    samples = [knot_curve(2.0 * math.pi * i / n) for i in range(n)]
    pts = [p for p, _ in samples]
    tans = [t for _, t in samples]
    # The tube must not touch itself: curve points far apart along the curve are more than
    # two radii apart. (Sampled at 256 points; "far" = more than 1/12 of the curve away.)
    coarse = pts[::4]
    nc = len(coarse)
    gap = nc // 12
    closest = min(
        math.sqrt(dot(sub(coarse[i], coarse[j]), sub(coarse[i], coarse[j])))
        for i in range(nc)
        for j in range(i + gap, min(nc, i + nc - gap + 1))
    )
    assert closest > 2.2 * rad, f"knot tube touches itself ({closest:.3f})"
    # ... and it bends less sharply than its radius (circumradius of consecutive samples).
    for i in range(n):
        a, b, c = pts[i - 1], pts[i], pts[(i + 1) % n]
        ab, ac = sub(b, a), sub(c, a)
        area2 = math.sqrt(dot(cross(ab, ac), cross(ab, ac)))
        circum = math.sqrt(dot(ab, ab) * dot(ac, ac) * dot(sub(c, b), sub(c, b))) / (2.0 * area2)
        assert circum > 2.0 * rad, f"knot tube folds at sample {i} ({circum:.3f})"
    # Rotation-minimising frame by double reflection (Wang, Juettler, Zheng & Liu 2008).
    t0 = tans[0]
    e = (1.0, 0.0, 0.0) if abs(t0[0]) < 0.9 else (0.0, 1.0, 0.0)
    r0 = normalize(sub(e, tuple(dot(e, t0) * c for c in t0)))
    frames = [r0]
    for i in range(n):
        x0, x1 = pts[i], pts[(i + 1) % n]
        ti, t1 = tans[i], tans[(i + 1) % n]
        ri = frames[i]
        v1 = sub(x1, x0)
        c1 = dot(v1, v1)
        k = 2.0 / c1 * dot(v1, ri)
        rl = (ri[0] - k * v1[0], ri[1] - k * v1[1], ri[2] - k * v1[2])
        k = 2.0 / c1 * dot(v1, ti)
        tl = (ti[0] - k * v1[0], ti[1] - k * v1[1], ti[2] - k * v1[2])
        v2 = sub(t1, tl)
        c2 = dot(v2, v2)
        k = 2.0 / c2 * dot(v2, rl) if c2 > 0.0 else 0.0
        frames.append(normalize((rl[0] - k * v2[0], rl[1] - k * v2[1], rl[2] - k * v2[2])))
    # The frame transported once round misses the first by an angle: spread it evenly.
    rn = frames[n]
    rn = normalize(sub(rn, tuple(dot(rn, t0) * c for c in t0)))
    closing = math.atan2(dot(t0, cross(rn, r0)), dot(rn, r0))
    positions, normals = [], []
    for i in range(n):
        t = tans[i]
        r = frames[i]
        r = normalize(sub(r, tuple(dot(r, t) * c for c in t)))
        r = rotate_about(r, t, closing * i / n)
        b = cross(t, r)
        p = pts[i]
        for j in range(m):
            a = 2.0 * math.pi * j / m
            ca, sa = math.cos(a), math.sin(a)
            nn = (ca * r[0] + sa * b[0], ca * r[1] + sa * b[1], ca * r[2] + sa * b[2])
            normals.append(nn)
            positions.append((p[0] + rad * nn[0], p[1] + rad * nn[1], p[2] + rad * nn[2]))
    tris = []
    for i in range(n):
        i1 = (i + 1) % n
        for j in range(m):
            j1 = (j + 1) % m
            a, b_, c, d = i * m + j, i * m + j1, i1 * m + j1, i1 * m + j
            tris.append((a, b_, c))
            tris.append((a, c, d))
    check_outward(positions, normals, tris, "knot.ply")
    header = (
        "ply\n"
        "format binary_little_endian 1.0\n"
        "comment generated by scripts/gen_assets.py (distray): (2,3) torus knot tube, "
        f"{n} x {m}, curve scale 1/3.2, radius {rad}\n"
        f"element vertex {len(positions)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {len(tris)}\n"
        "property list uchar int vertex_indices\n"
        "end_header\n"
    ).encode()
    flat = []
    for p, q in zip(positions, normals):
        flat.extend(p)
        flat.extend(q)
    body = struct.pack(f"<{len(flat)}f", *flat)
    face = struct.Struct("<B3i")
    faces = b"".join(face.pack(3, a, b_, c) for (a, b_, c) in tris)
    return header + body + faces, len(positions), len(tris), math.degrees(closing)


# ---------------------------------------------------------------------------------------
# Driver


def generate(out):
    """Writes every generated asset into `out`; returns {name: note} for the summary."""
    os.makedirs(out, exist_ok=True)
    notes = {}

    def put(name, data, note=""):
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
        notes[name] = note

    obj, mtl, nv, nt = cube_files()
    put("cube.obj", obj, f"{nv} vertices, {nt} triangles")
    put("cube.mtl", mtl)
    put("crate wood.png", crate_png(), "256 x 256")
    fields = brick_fields()
    bh = bricks_height(fields)
    put("bricks.png", bricks_png(fields), "512 x 512")
    put("bricks_height.png", grey_png(BRICK_N, BRICK_N, bh), "512 x 512")
    put("bricks_normal.png", normal_map_png(BRICK_N, BRICK_N, bh, 2.25), "512 x 512")
    put("tiles.png", tiles_png(), "512 x 512")
    put("dents_normal.png", dents_normal_png(), "512 x 256")
    put("dimples_height.png", dimples_height_png(), "512 x 256")
    ply, nv, nt, _twist = knot_file()
    put("knot.ply", ply, f"{nv} vertices, {nt} triangles")
    return notes


def find_source():
    for d in SOURCE_DIRS:
        if all(os.path.isfile(os.path.join(d, name)) for name in COPIED):
            return d
    return None


def sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def copy_sources(out):
    src = find_source()
    for name, digest in COPIED.items():
        dst = os.path.join(out, name)
        if src is not None:
            shutil.copyfile(os.path.join(src, name), dst)
        elif not os.path.isfile(dst):
            sys.exit(f"gen_assets: {name}: not found in {' or '.join(SOURCE_DIRS)}")
        if sha256(dst) != digest:
            sys.exit(f"gen_assets: {name}: SHA-256 {sha256(dst)} is not the recorded {digest}")


def compare(name, new_path, old_path):
    """None when the committed file matches, else why not."""
    if not os.path.isfile(old_path):
        return "missing"
    with open(new_path, "rb") as f:
        new = f.read()
    with open(old_path, "rb") as f:
        old = f.read()
    if not name.endswith(".png"):
        if new == old:
            return None
        if len(new) != len(old):
            return f"{len(old)} bytes, expected {len(new)}"
        first = next(i for i in range(len(new)) if new[i] != old[i])
        return f"bytes differ from offset {first}"
    try:
        w1, h1, c1, d1, p1 = decode_png(new)
        w0, h0, c0, d0, p0 = decode_png(old)
    except (ValueError, zlib.error, struct.error) as e:
        return f"cannot decode: {e}"
    if (w0, h0) != (w1, h1):
        return f"{w0} x {h0}, expected {w1} x {h1}"
    if (c0, d0) != (c1, d1):
        return f"colour type {c0} depth {d0}, expected {c1} depth {d1}"
    if p0 != p1:
        diff = sum(1 for a, b in zip(p0, p1) if a != b)
        return f"{diff} samples differ"
    return None


def check(committed):
    bad = 0
    with tempfile.TemporaryDirectory(prefix="gen_assets.") as tmp:
        generate(tmp)
        names = sorted(os.listdir(tmp))
        for name in names:
            why = compare(name, os.path.join(tmp, name), os.path.join(committed, name))
            if why is None:
                print(f"ok {name}")
            else:
                print(f"DIFFERS {name}: {why}")
                bad += 1
    src = find_source()
    for name, digest in COPIED.items():
        path = os.path.join(committed, name)
        if not os.path.isfile(path):
            why = "missing"
        elif src is not None and sha256(path) != sha256(os.path.join(src, name)):
            why = f"not the same as {os.path.join(src, name)}"
        elif sha256(path) != digest:
            why = "SHA-256 is not the recorded one"
        else:
            why = None
        if why is None:
            print(f"ok {name}")
        else:
            print(f"DIFFERS {name}: {why}")
            bad += 1
    return 1 if bad else 0


def main():
    ap = argparse.ArgumentParser(description="Generates scenes/assets/seed/ (see the docstring).")
    ap.add_argument("--out", default=DEFAULT_OUT, help="output folder (default: %(default)s)")
    ap.add_argument("--check", action="store_true",
                    help="regenerate into a temporary folder and compare with --out")
    args = ap.parse_args()
    if args.check:
        sys.exit(check(args.out))
    notes = generate(args.out)
    copy_sources(args.out)
    for name in list(notes) + list(COPIED):
        size = os.path.getsize(os.path.join(args.out, name))
        note = notes.get(name, "copied")
        print(f"{name:20} {size:>9} bytes  {note}".rstrip())


if __name__ == "__main__":
    main()
