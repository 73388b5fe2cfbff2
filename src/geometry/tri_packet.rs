//! Four triangles stored by coordinate and tested against one ray side by side: the lanes are
//! triangles, as in Embree's `Triangle4` leaves. Each lane performs exactly the operations of
//! the scalar [`WatertightRay::intersect_k`] in its order, so a packet finds the same hits,
//! bit for bit, as testing its triangles one by one, on every instruction set.
use super::triangle::{TriHit, WatertightRay, edge_f64, mixed_signs};
use glam::{BVec4A, Vec3A, Vec4};

/// Triangles per packet: a mesh's BVH leaf holds at most this many.
pub const PACKET: usize = 4;

/// Up to four triangles: `v[vertex][axis]` holds that coordinate of the four triangles' vertex.
/// Unused lanes hold NaN, which no ray hits.
#[derive(Clone, Copy, Debug)]
pub struct TriPacket {
    v: [[Vec4; 3]; 3],
}

impl TriPacket {
    /// A packet of `tris` (one to four triangles).
    pub fn new(tris: &[[Vec3A; 3]]) -> Self {
        debug_assert!(!tris.is_empty() && tris.len() <= PACKET);
        let mut v = [[[f32::NAN; PACKET]; 3]; 3];
        for (lane, t) in tris.iter().enumerate() {
            for (k, vertex) in t.iter().enumerate() {
                for a in 0..3 {
                    v[k][a][lane] = vertex[a];
                }
            }
        }
        TriPacket {
            v: v.map(|k| k.map(Vec4::from_array)),
        }
    }

    /// The vertices of lane `lane`.
    #[inline]
    pub fn vertices(&self, lane: usize) -> [Vec3A; 3] {
        let l = lane % PACKET;
        [0, 1, 2].map(|k| Vec3A::new(self.v[k][0][l], self.v[k][1][l], self.v[k][2][l]))
    }
}

/// Recomputes in f64 the edge functions of lanes `redo` (which have an edge exactly zero in
/// f32), and returns `live` without the lanes whose recomputed edges have mixed signs. Out of
/// line, so that the common path keeps its registers.
#[cold]
#[inline(never)]
fn redo_edges(mut redo: u32, mut live: u32, x: [Vec4; 3], y: [Vec4; 3], e: [&mut Vec4; 3]) -> u32 {
    while redo != 0 {
        let l = redo.trailing_zeros() as usize;
        redo &= redo - 1;
        let a0 = edge_f64(x[1][l], y[2][l], y[1][l], x[2][l]);
        let a1 = edge_f64(x[2][l], y[0][l], y[2][l], x[0][l]);
        let a2 = edge_f64(x[0][l], y[1][l], y[0][l], x[1][l]);
        e[0][l] = a0;
        e[1][l] = a1;
        e[2][l] = a2;
        if mixed_signs(a0, a1, a2) {
            live &= !(1 << l);
        }
    }
    live
}

/// The lanes where any of three masks is set, as bits.
#[inline(always)]
fn any3(a: BVec4A, b: BVec4A, c: BVec4A) -> u32 {
    (a | b | c).bitmask()
}

impl WatertightRay {
    /// [`WatertightRay::intersect_packet`] one lane at a time with the scalar test: the
    /// portable kernel (the `scalar` instruction-set level), with the same answers.
    #[inline]
    pub fn intersect_lanes<const KZ: usize>(
        &self,
        p: &TriPacket,
        tmax: f32,
    ) -> Option<(usize, TriHit)> {
        let mut best: Option<(usize, TriHit)> = None;
        for lane in 0..PACKET {
            if p.v[0][0][lane].is_nan() {
                continue;
            }
            if let Some(h) = self.intersect_k::<KZ>(&p.vertices(lane), tmax)
                && best.is_none_or(|(_, b)| h.t < b.t)
            {
                best = Some((lane, h));
            }
        }
        best
    }

    /// The closest hit with `0 < t < tmax` among the packet's triangles, with its lane; on
    /// equal distances the lower lane wins, as if the lanes were tested in order. `KZ` must
    /// equal `self.kz`.
    #[inline(always)]
    pub fn intersect_packet<const KZ: usize>(
        &self,
        p: &TriPacket,
        tmax: f32,
    ) -> Option<(usize, TriHit)> {
        let [sx, sy, sz] = self.s;
        let o = self.o.to_array();
        // The permutation of `permute::<KZ>`: which stored axis becomes x, y and z.
        let (ax, ay, az) = match KZ {
            0 => (1, 2, 0),
            1 => (2, 0, 1),
            _ => (0, 1, 2),
        };
        let (ox, oy, oz) = (Vec4::splat(o[ax]), Vec4::splat(o[ay]), Vec4::splat(o[az]));
        let (sx, sy) = (Vec4::splat(sx), Vec4::splat(sy));
        let vertex = |k: usize| {
            let v = &p.v[k];
            let pz = v[az] - oz;
            ((v[ax] - ox) + sx * pz, (v[ay] - oy) + sy * pz, pz)
        };
        let (x0, y0, z0) = vertex(0);
        let (x1, y1, z1) = vertex(1);
        let (x2, y2, z2) = vertex(2);
        let mut e0 = x1 * y2 - y1 * x2;
        let mut e1 = x2 * y0 - y2 * x0;
        let mut e2 = x0 * y1 - y0 * x1;
        let zero = Vec4::ZERO;
        let neg = any3(e0.cmplt(zero), e1.cmplt(zero), e2.cmplt(zero));
        let pos = any3(e0.cmpgt(zero), e1.cmpgt(zero), e2.cmpgt(zero));
        let mut live = !(neg & pos) & 0xf;
        if live == 0 {
            return None;
        }
        // Edges exactly zero in f32 are recomputed in f64 (rare: rays through edges).
        let redo = live & any3(e0.cmpeq(zero), e1.cmpeq(zero), e2.cmpeq(zero));
        if redo != 0 {
            live = redo_edges(
                redo,
                live,
                [x0, x1, x2],
                [y0, y1, y2],
                [&mut e0, &mut e1, &mut e2],
            );
        }
        let det = e0 + e1 + e2;
        let t_scaled = (e0 * z0 + e1 * z1 + e2 * z2) * Vec4::splat(sz);
        let tmax_det = Vec4::splat(tmax) * det;
        let rejected = det.cmpeq(zero).bitmask()
            | (det.cmplt(zero) & (t_scaled.cmpge(zero) | t_scaled.cmplt(tmax_det))).bitmask()
            | (det.cmpgt(zero) & (t_scaled.cmple(zero) | t_scaled.cmpgt(tmax_det))).bitmask();
        live &= !rejected;
        if live == 0 {
            return None;
        }
        let inv = Vec4::ONE / det;
        let t = t_scaled * inv;
        live &= (t.cmpgt(zero) & t.cmplt(Vec4::splat(tmax))).bitmask();
        if live == 0 {
            return None;
        }
        let mut l = live.trailing_zeros() as usize;
        live &= live - 1;
        while live != 0 {
            let k = live.trailing_zeros() as usize;
            live &= live - 1;
            if t[k] < t[l] {
                l = k;
            }
        }
        Some((
            l,
            TriHit {
                t: t[l],
                b1: e1[l] * inv[l],
                b2: e2[l] * inv[l],
            },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    /// Each lane of a packet gives, bit for bit, the scalar test's answer for its triangle, and
    /// the packet returns the first lane at the smallest distance.
    #[test]
    fn packets_match_the_scalar_test_lane_by_lane() {
        let mut s = 987654321u32;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32 * 4.0 - 2.0
        };
        let mut hits = 0;
        for i in 0..20_000 {
            let n = 1 + i % PACKET;
            let o = vec3a(next(), next(), next());
            // Every other packet has triangles sharing an exactly representable edge point with
            // the ray, which exercises the f64 recomputation.
            let edge = i % 2 == 0;
            let d = if edge {
                vec3a(0.5, 0.25, 0.0) - o
            } else {
                vec3a(next(), next(), next())
            };
            let tris: Vec<[Vec3A; 3]> = (0..n)
                .map(|_| {
                    let v0 = vec3a(next(), next(), next());
                    let v1 = vec3a(next(), next(), next());
                    let v2 = if edge {
                        vec3a(0.5, 0.25, 0.0)
                    } else {
                        vec3a(next(), next(), next())
                    };
                    [v0, v1, v2]
                })
                .collect();
            let r = WatertightRay::new(o, d);
            let packet = TriPacket::new(&tris);
            let (got, lanes) = match r.kz {
                0 => (
                    r.intersect_packet::<0>(&packet, 10.0),
                    r.intersect_lanes::<0>(&packet, 10.0),
                ),
                1 => (
                    r.intersect_packet::<1>(&packet, 10.0),
                    r.intersect_lanes::<1>(&packet, 10.0),
                ),
                _ => (
                    r.intersect_packet::<2>(&packet, 10.0),
                    r.intersect_lanes::<2>(&packet, 10.0),
                ),
            };
            let mut want: Option<(usize, TriHit)> = None;
            for (l, t) in tris.iter().enumerate() {
                if let Some(h) = r.intersect(t, 10.0)
                    && want.is_none_or(|(_, w)| h.t < w.t)
                {
                    want = Some((l, h));
                }
            }
            hits += want.is_some() as u32;
            let bits = |h: Option<(usize, TriHit)>| {
                h.map(|(l, h)| (l, h.t.to_bits(), h.b1.to_bits(), h.b2.to_bits()))
            };
            assert_eq!(bits(got), bits(want), "packet {tris:?}, ray {o} {d}");
            assert_eq!(bits(lanes), bits(want), "lanes {tris:?}, ray {o} {d}");
            for (l, t) in tris.iter().enumerate() {
                assert_eq!(packet.vertices(l), *t);
            }
        }
        assert!(hits > 1000, "{hits} hits");
    }
}
