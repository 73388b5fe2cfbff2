#!/usr/bin/env bash
# Times distray and POV-Ray 3.7 side by side on the area_sphere scene, in one run, and prints
# the ratio POV-Ray time / distray time.
#
# The scene: scenes/area_sphere.toml (distray) and its translation scripts/peers/area_sphere.pov
# (POV-Ray; its header lists every choice): a glass sphere between two facing mirrors under an
# 8 x 8 area light sampled 32 x 32 = 1024 times per diffuse shading point, Whitted ray tracing to
# depth 24, branches below weight 1e-3 dropped (POV-Ray: max_trace_level 24, adc_bailout 0.001).
#
# Equal work per pixel: distray takes 36 samples per pixel (6 x 6 stratified, the scene's spp)
# with a box filter. POV-Ray's adaptive anti-aliasing cannot be forced to exactly 36 rays, so it
# renders at 6x the resolution with anti-aliasing off (-A) and the image is box-filtered 6 x 6
# (in linear light, from POV-Ray's Radiance .hdr output, then clamped and sRGB-encoded as
# distray's PNG is): both trace exactly 36 camera rays per output pixel. Only the povray process
# is timed; the down-sampling (python3 stdlib) is not.
#
# Both on --threads (default 2) threads: distray --threads N, POV-Ray +WTN. The renders are
# interleaved (distray, POV-Ray, distray, ...) for --reps repetitions; each is timed by wall
# clock, and the table gives each one's runs, median, and the ratio of the medians. It also
# compares the last two images' mean linear brightness and prints distray's `diff` of them.
#
# Output in target/bench-povray/: times.csv (rep,renderer,seconds), distray.png, povray.png (the
# down-sampled image), povray_full.hdr (POV-Ray's full-resolution image), povray.log and
# distray.log (the last run's output), distray.json (distray's --stats).
#
# Usage: scripts/bench-povray.sh [--reps N] [--size WxH] [--threads N]
#        defaults: --reps 3 --size 256x192 --threads 2
# Env:   DISTRAY=path/to/distray   (default target/release/distray; built when missing)
# Needs: python3; installs povray with apt-get when it is missing (root, or sudo).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

REPS=3
SIZE=256x192
THREADS=2
SS=6 # POV-Ray renders SS x SS pixels per output pixel: SS^2 = distray's 36 spp
while [ $# -gt 0 ]; do
  case "$1" in
    --reps) REPS=$2; shift ;;
    --size) SIZE=$2; shift ;;
    --threads) THREADS=$2; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
W=${SIZE%x*}
H=${SIZE#*x}
SCENE=scenes/area_sphere.toml
POV=scripts/peers/area_sphere.pov
OUT=target/bench-povray
mkdir -p "$OUT"

DISTRAY=${DISTRAY:-target/release/distray}
if [ ! -x "$DISTRAY" ]; then
  cargo build --release -q
fi
if ! command -v povray >/dev/null 2>&1; then
  SUDO=""
  [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq povray >/dev/null
fi

now() { date +%s.%N; }
elapsed() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.3f}')" "$1" "$2"; }

echo "== area_sphere ${W}x${H}, 36 camera rays per pixel, 1024 shadow rays per diffuse hit," \
  "depth 24, $THREADS threads, $REPS reps (load: $(cut -d' ' -f1-3 /proc/loadavg))"
echo "rep,renderer,seconds" > "$OUT/times.csv"
for rep in $(seq 1 "$REPS"); do
  t0=$(now)
  "$DISTRAY" render "$SCENE" --size "${W}x${H}" --threads "$THREADS" -o "$OUT/distray.png" \
    --quiet --stats "$OUT/distray.json" > "$OUT/distray.log" 2>&1 || { cat "$OUT/distray.log" >&2; exit 1; }
  t1=$(now)
  d=$(elapsed "$t0" "$t1")
  echo "$rep,distray,$d" >> "$OUT/times.csv"
  echo "rep $rep: distray $d s"

  t0=$(now)
  povray +I"$POV" +O"$OUT/povray_full.hdr" +FH +W$((W * SS)) +H$((H * SS)) -A +WT"$THREADS" \
    -D +Q9 -P > "$OUT/povray.log" 2>&1 || { tail -n 30 "$OUT/povray.log" >&2; exit 1; }
  t1=$(now)
  p=$(elapsed "$t0" "$t1")
  echo "$rep,povray,$p" >> "$OUT/times.csv"
  echo "rep $rep: povray  $p s"
done

# Down-sample POV-Ray's image (not timed), then compare the two images' brightness.
python3 - "$OUT/povray_full.hdr" "$OUT/povray.png" "$SS" "$OUT/distray.png" <<'PY'
import struct, sys, zlib

def read_hdr(path):
    """Radiance RGBE (flat or new run-length encoded) -> (w, h, flat list of linear RGB)."""
    data = open(path, "rb").read()
    pos = 0
    while True:  # header lines, up to an empty one
        end = data.index(b"\n", pos)
        line, pos = data[pos:end], end + 1
        if line == b"":
            break
        if line.startswith(b"FORMAT=") and line != b"FORMAT=32-bit_rle_rgbe":
            raise SystemExit(f"{path}: unsupported {line.decode()}")
    end = data.index(b"\n", pos)
    dims, pos = data[pos:end].split(), end + 1
    if dims[0] != b"-Y" or dims[2] != b"+X":
        raise SystemExit(f"{path}: unsupported orientation {dims}")
    h, w = int(dims[1]), int(dims[3])
    out = []
    for _ in range(h):
        if 8 <= w < 32768 and data[pos] == 2 and data[pos + 1] == 2 and not data[pos + 2] & 0x80:
            pos += 4
            chans = []
            for _c in range(4):
                row = bytearray()
                while len(row) < w:
                    n = data[pos]
                    if n > 128:
                        row += bytes([data[pos + 1]]) * (n - 128)
                        pos += 2
                    else:
                        row += data[pos + 1:pos + 1 + n]
                        pos += 1 + n
                chans.append(row)
            r, g, b, e = chans
        else:  # flat
            raw = data[pos:pos + 4 * w]
            pos += 4 * w
            r, g, b, e = raw[0::4], raw[1::4], raw[2::4], raw[3::4]
        for x in range(w):
            if e[x] == 0:
                out += (0.0, 0.0, 0.0)
            else:
                f = 2.0 ** (e[x] - 136)
                out += ((r[x] + 0.5) * f, (g[x] + 0.5) * f, (b[x] + 0.5) * f)
    return w, h, out

def srgb_encode(v):
    v = min(max(v, 0.0), 1.0)
    v = 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055
    return int(round(255 * v))

def srgb_decode(c):
    c /= 255
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

def write_png(path, w, h, rgb8):
    rows = b"".join(b"\0" + bytes(rgb8[3 * w * y:3 * w * (y + 1)]) for y in range(h))
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    open(path, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                           + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))

def read_png(path):
    """8-bit RGB or RGBA, non-interlaced PNG -> (w, h, flat list of 8-bit RGB)."""
    data = open(path, "rb").read()
    pos, idat = 8, b""
    while pos < len(data):
        n, t = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if t == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or ctype not in (2, 6) or interlace:
                raise SystemExit(f"{path}: unsupported PNG (depth {depth}, colour type {ctype})")
        elif t == b"IDAT":
            idat += body
        pos += 12 + n
    bpp = 3 if ctype == 2 else 4
    raw, stride = zlib.decompress(idat), w * bpp
    prev, out, p = bytearray(stride), [], 0
    for _ in range(h):
        ft, line = raw[p], bytearray(raw[p + 1:p + 1 + stride])
        p += 1 + stride
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if ft == 1: line[i] = (line[i] + a) & 255
            elif ft == 2: line[i] = (line[i] + b) & 255
            elif ft == 3: line[i] = (line[i] + (a + b) // 2) & 255
            elif ft == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line if bpp == 3 else [v for i, v in enumerate(line) if i % 4 != 3]
        prev = line
    return w, h, out

hdr, png, ss, dpng = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
fw, fh, full = read_hdr(hdr)
w, h = fw // ss, fh // ss
rgb8 = []
for y in range(h):
    for x in range(w):
        for c in range(3):
            s = 0.0
            for yy in range(y * ss, y * ss + ss):
                base = 3 * (yy * fw + x * ss) + c
                s += sum(full[base:base + 3 * ss:3])
            rgb8.append(srgb_encode(s / (ss * ss)))
write_png(png, w, h, rgb8)

lut = [srgb_decode(i) for i in range(256)]
dw, dh, d8 = read_png(dpng)
mean = lambda v: sum(lut[c] for c in v) / len(v)
md, mp = mean(d8), mean(rgb8)
region = lambda v, ww, x0, x1, y0, y1: [v[3 * (y * ww + x) + c] for y in range(y0, y1)
                                        for x in range(x0, x1) for c in range(3)]
print(f"mean linear brightness: distray {md:.4f}, POV-Ray {mp:.4f}, POV-Ray/distray {mp / md:.3f}")
# The floor just in front of the sphere, bottom-centre of the frame (lit, unshadowed).
fd = mean(region(d8, dw, dw * 3 // 8, dw * 5 // 8, dh * 7 // 8, dh))
fp = mean(region(rgb8, w, w * 3 // 8, w * 5 // 8, h * 7 // 8, h))
print(f"floor (bottom-centre eighth): distray {fd:.4f}, POV-Ray {fp:.4f}, POV-Ray/distray {fp / fd:.3f}")
PY
"$DISTRAY" diff "$OUT/distray.png" "$OUT/povray.png" | sed 's/^/distray diff distray.png povray.png: /'

python3 - "$OUT/times.csv" "$OUT/distray.json" "$OUT/povray.log" <<'PY'
import csv, json, re, statistics, sys
runs = {}
for r in csv.DictReader(open(sys.argv[1])):
    runs.setdefault(r["renderer"], []).append(float(r["seconds"]))
med = {k: statistics.median(v) for k, v in runs.items()}
rays_d = json.load(open(sys.argv[2]))["rays"]
log = open(sys.argv[3]).read()
num = lambda pat: int(re.search(pat, log).group(1)) if re.search(pat, log) else 0
rays_p = num(r"Rays:\s+(\d+)") + num(r"Shadow Ray Tests:\s+(\d+)")
print()
print(f"{'renderer':10s} {'median s':>9s}  {'rays (camera+specular+shadow)':>30s}  runs (s)")
for k, rays in (("distray", rays_d), ("povray", rays_p)):
    print(f"{k:10s} {med[k]:9.2f}  {rays:30,d}  " + " ".join(f"{t:.2f}" for t in runs[k]))
print(f"ratio POV-Ray time / distray time = {med['povray'] / med['distray']:.2f}")
PY
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "images: $OUT/distray.png  $OUT/povray.png  (csv: $OUT/times.csv)"
