/* Native Embree 3 ray-traversal peer, beside scripts/peers/embree_rays.py (embreex).
 * Usage: embree_native MESH.ply RAYS1.bin [RAYS2.bin ...]   (built and run by embree_native.sh)
 * Reads the files `embree_rays.py --write-dir D` writes: D/sphere.ply (binary_little_endian,
 * element vertex with float x y z, element face with list uchar int vertex_indices, all faces
 * triangles) and D/rays_*.bin (raw little-endian float32, 6 per ray: ox oy oz dx dy dz).
 * Device rtcNewDevice("threads=1"), one RTC_GEOMETRY_TYPE_TRIANGLE geometry (new buffers), default
 * scene flags and build quality; build_seconds times rtcCommitScene only. Per rays file, one
 * single-threaded loop of rtcIntersect1 (tnear 0, tfar inf, mask -1, flags 0), timed with
 * CLOCK_MONOTONIC (the loop includes filling each RTCRayHit; the file is read beforehand).
 * stdout: one JSON line per rays file, in the Python peer's format (json.dumps spacing, floats
 * as Python's repr, seconds rounded to 4 places), kind = file stem without a leading "rays_":
 *   {"renderer": "embree-native", "kind": "coherent", "rays": N, "seconds": S,
 *    "rays_per_second": R, "hits": H, "build_seconds": B}
 * Assumes a little-endian host (x86-64, aarch64). Errors go to stderr, exit status 1 (2: usage). */
#define _POSIX_C_SOURCE 200809L
#include <embree3/rtcore.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static char g_ctx[512] = "creating the device"; /* what is being done, for Embree errors */
static int g_err = 0;

static void die(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  fputs("embree-native: ", stderr);
  vfprintf(stderr, fmt, ap);
  fputc('\n', stderr);
  va_end(ap);
  exit(1);
}

static void on_error(void *user, enum RTCError code, const char *str) {
  (void)user;
  fprintf(stderr, "embree-native: Embree error %d (%s) while %s\n", (int)code, str ? str : "?",
          g_ctx);
  g_err = 1;
}

static void check(RTCDevice dev) {
  enum RTCError e = rtcGetDeviceError(dev);
  if (g_err) exit(1);
  if (e != RTC_ERROR_NONE) die("Embree error %d while %s", (int)e, g_ctx);
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Whole file into memory; *size = its length. */
static unsigned char *slurp(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  if (!f) die("%s: %s", path, strerror(errno));
  if (fseek(f, 0, SEEK_END) != 0) die("%s: cannot seek: %s", path, strerror(errno));
  long n = ftell(f);
  if (n < 0 || fseek(f, 0, SEEK_SET) != 0) die("%s: cannot get size: %s", path, strerror(errno));
  unsigned char *buf = malloc(n > 0 ? (size_t)n : 1);
  if (!buf) die("%s: out of memory (%ld bytes)", path, n);
  if (fread(buf, 1, (size_t)n, f) != (size_t)n) die("%s: read error", path);
  fclose(f);
  *size = (size_t)n;
  return buf;
}

/* Python's repr() of a float: shortest round-trip digits, exponent form if < 1e-4 or >= 1e16 */
static void pyrepr(char *out, size_t cap, double v) {
  char e[40];
  int p = 1;
  if (isnan(v)) { snprintf(out, cap, "NaN"); return; }
  if (isinf(v)) { snprintf(out, cap, v > 0 ? "Infinity" : "-Infinity"); return; }
  for (; p < 17; p++) {
    snprintf(e, sizeof e, "%.*e", p - 1, v);
    if (strtod(e, NULL) == v) break;
  }
  snprintf(e, sizeof e, "%.*e", p - 1, v);
  int x = atoi(strchr(e, 'e') + 1);
  if (x < -4 || x >= 16) { snprintf(out, cap, "%s", e); return; }
  snprintf(out, cap, "%.*f", p - 1 - x > 0 ? p - 1 - x : 0, v);
  if (!strchr(out, '.')) strncat(out, ".0", cap - strlen(out) - 1);
}

static double round4(double v) { /* Python's round(v, 4) */
  char b[64];
  snprintf(b, sizeof b, "%.4f", v);
  return strtod(b, NULL);
}

/* Parse the PLY header, fill the geometry's vertex and index buffers; return the face count. */
static size_t load_ply(const char *path, RTCDevice dev, RTCGeometry geom, size_t *nv_out) {
  size_t size, pos = 0, nv = 0, nf = 0;
  unsigned char *buf = slurp(path, &size);
  int lineno = 0, elem = 0, nprop = 0, done = 0; /* elem: 0 none, 1 vertex, 2 face */
  static const char *xyz[3] = {"x", "y", "z"};
  if (size < 4 || memcmp(buf, "ply", 3) || (buf[3] != '\n' && buf[3] != '\r'))
    die("%s: not a PLY file (does not start with a \"ply\" line)", path);
  while (!done) {
    unsigned char *nl = pos < size ? memchr(buf + pos, '\n', size - pos) : NULL;
    char line[256], t[5][64];
    if (!nl) die("%s: not a PLY file (no end_header line)", path);
    size_t len = (size_t)(nl - (buf + pos));
    if (len && buf[pos + len - 1] == '\r') len--;
    lineno++;
    if (len >= sizeof line) {
      if (len >= 7 && !memcmp(buf + pos, "comment", 7)) { pos = (size_t)(nl - buf) + 1; continue; }
      die("%s: PLY header line %d too long", path, lineno);
    }
    memcpy(line, buf + pos, len);
    line[len] = 0;
    pos = (size_t)(nl - buf) + 1;
    int n = sscanf(line, "%63s %63s %63s %63s %63s", t[0], t[1], t[2], t[3], t[4]);
    if (lineno == 1) {
      if (n != 1 || strcmp(t[0], "ply")) die("%s: not a PLY file (no \"ply\" first line)", path);
    } else if (n < 1 || !strcmp(t[0], "comment") || !strcmp(t[0], "obj_info")) {
      continue;
    } else if (!strcmp(t[0], "format")) {
      if (n != 3 || strcmp(t[1], "binary_little_endian") || strcmp(t[2], "1.0"))
        die("%s: unsupported PLY format \"%s\" (need binary_little_endian 1.0)", path, line);
    } else if (!strcmp(t[0], "element")) {
      char *end;
      if (n != 3) die("%s: bad PLY element line \"%s\"", path, line);
      unsigned long long c = strtoull(t[2], &end, 10);
      if (*end || t[2][0] == '-' || c > 0x7fffffffull)
        die("%s: bad element count in \"%s\"", path, line);
      if (elem == 0 && !strcmp(t[1], "vertex")) nv = (size_t)c;
      else if (elem == 1 && !strcmp(t[1], "face")) nf = (size_t)c;
      else die("%s: unsupported PLY element \"%s\" (need vertex, then face)", path, line);
      if (elem == 1 && nprop != 3) die("%s: vertex element needs exactly float x, y, z", path);
      elem++;
      nprop = 0;
    } else if (!strcmp(t[0], "property")) {
      if (elem == 1 && nprop < 3 && n == 3 &&
          (!strcmp(t[1], "float") || !strcmp(t[1], "float32")) &&
          !strcmp(t[2], xyz[nprop])) {
        nprop++;
      } else if (elem == 2 && nprop == 0 && n == 5 && !strcmp(t[1], "list") &&
                 (!strcmp(t[2], "uchar") || !strcmp(t[2], "uint8")) &&
                 (!strcmp(t[3], "int") || !strcmp(t[3], "int32") || !strcmp(t[3], "uint") ||
                  !strcmp(t[3], "uint32")) &&
                 (!strcmp(t[4], "vertex_indices") || !strcmp(t[4], "vertex_index"))) {
        nprop++;
      } else {
        die("%s: unsupported PLY property \"%s\" (need vertex: float x, y, z; face: list uchar int "
            "vertex_indices)", path, line);
      }
    } else if (!strcmp(t[0], "end_header")) {
      done = 1;
    } else {
      die("%s: unexpected PLY header line \"%s\"", path, line);
    }
  }
  if (elem != 2 || nprop != 1)
    die("%s: PLY header lacks element vertex / element face with vertex_indices", path);
  if (nv == 0 || nf == 0) die("%s: empty mesh (%zu vertices, %zu faces)", path, nv, nf);
  if (size - pos != nv * 12 + nf * 13)
    die("%s: %zu data bytes after the header, expected %zu (%zu vertices * 12 + %zu faces * 13)",
        path, size - pos, nv * 12 + nf * 13, nv, nf);
  float *v = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, nv);
  check(dev);
  memcpy(v, buf + pos, nv * 12);
  unsigned *idx = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, nf);
  check(dev);
  for (size_t i = 0; i < nf; i++) {
    const unsigned char *f = buf + pos + nv * 12 + i * 13;
    if (f[0] != 3) die("%s: face %zu has %u vertices (only triangles supported)", path, i, f[0]);
    memcpy(idx + 3 * i, f + 1, 12);
    for (int k = 0; k < 3; k++)
      if (idx[3 * i + k] >= nv)
        die("%s: face %zu: vertex index %u out of range (%zu vertices)", path, i,
            idx[3 * i + k], nv);
  }
  free(buf);
  *nv_out = nv;
  return nf;
}

static size_t check_rays(const char *path, size_t size) {
  if (size == 0 || size % 24)
    die("%s: size %zu bytes is not a positive multiple of 24 (6 float32 per ray)", path, size);
  return size / 24;
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s MESH.ply RAYS1.bin [RAYS2.bin ...]\n", argv[0]);
    return 2;
  }
  for (int a = 2; a < argc; a++) { /* fail before the build on a missing or bad rays file */
    FILE *f = fopen(argv[a], "rb");
    if (!f) die("%s: %s", argv[a], strerror(errno));
    if (fseek(f, 0, SEEK_END) != 0 || ftell(f) < 0) die("%s: cannot get size", argv[a]);
    check_rays(argv[a], (size_t)ftell(f));
    fclose(f);
  }
  RTCDevice dev = rtcNewDevice("threads=1");
  if (!dev) die("rtcNewDevice(\"threads=1\"): Embree error %d", (int)rtcGetDeviceError(NULL));
  rtcSetDeviceErrorFunction(dev, on_error, NULL);
  snprintf(g_ctx, sizeof g_ctx, "loading %s", argv[1]);
  RTCScene scene = rtcNewScene(dev);
  RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  check(dev);
  size_t nv, nf = load_ply(argv[1], dev, geom, &nv);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  check(dev);
  snprintf(g_ctx, sizeof g_ctx, "building the BVH of %s", argv[1]);
  double t0 = now();
  rtcCommitScene(scene);
  double build = now() - t0;
  check(dev);
  fprintf(stderr, "mesh: %zu vertices, %zu triangles; build %.3f s\n", nv, nf, build);

  for (int a = 2; a < argc; a++) {
    size_t size;
    float *rays = (float *)slurp(argv[a], &size);
    size_t n = check_rays(argv[a], size), hits = 0;
    const char *base = strrchr(argv[a], '/');
    char kind[256], rs[64], rps[64], bs[64];
    base = base ? base + 1 : argv[a];
    const char *dot = strrchr(base, '.');
    size_t klen = dot && dot != base ? (size_t)(dot - base) : strlen(base);
    if (klen >= 5 && !strncmp(base, "rays_", 5)) { base += 5; klen -= 5; }
    size_t k = 0; /* JSON-escaped stem */
    for (size_t i = 0; i < klen && k + 7 < sizeof kind; i++) {
      unsigned char c = (unsigned char)base[i];
      if (c == '"' || c == '\\') { kind[k++] = '\\'; kind[k++] = (char)c; }
      else if (c < 0x20) k += (size_t)snprintf(kind + k, sizeof kind - k, "\\u%04x", c);
      else kind[k++] = (char)c;
    }
    kind[k] = 0;
    snprintf(g_ctx, sizeof g_ctx, "tracing %s", argv[a]);
    struct RTCIntersectContext ictx;
    rtcInitIntersectContext(&ictx);
    t0 = now();
    for (size_t i = 0; i < n; i++) {
      const float *r = rays + 6 * i;
      struct RTCRayHit rh;
      rh.ray.org_x = r[0]; rh.ray.org_y = r[1]; rh.ray.org_z = r[2];
      rh.ray.dir_x = r[3]; rh.ray.dir_y = r[4]; rh.ray.dir_z = r[5];
      rh.ray.tnear = 0.0f; rh.ray.tfar = INFINITY; rh.ray.time = 0.0f;
      rh.ray.mask = (unsigned)-1; rh.ray.id = (unsigned)i; rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &ictx, &rh);
      hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
    double dt = now() - t0;
    check(dev);
    free(rays);
    fprintf(stderr, "%.*s: %.3f s\n", (int)klen, base, dt);
    pyrepr(rs, sizeof rs, round4(dt));
    pyrepr(rps, sizeof rps, (double)n / dt);
    pyrepr(bs, sizeof bs, round4(build));
    printf("{\"renderer\": \"embree-native\", \"kind\": \"%s\", \"rays\": %zu, \"seconds\": %s, "
           "\"rays_per_second\": %s, \"hits\": %zu, \"build_seconds\": %s}\n",
           kind, n, rs, rps, hits, bs);
    fflush(stdout);
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(dev);
  return 0;
}
