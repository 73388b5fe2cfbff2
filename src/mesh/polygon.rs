//! Polygon faces into triangles: a fan where the fan stays inside the polygon (every convex
//! polygon, and every triangle and quad: what every tool does, so those meshes keep their
//! triangles), ear clipping in the polygon's best-fit plane for polygons of five or more
//! vertices where it would not (a wall with a notch, an L-shaped face).
//!
//! The plane is Newell's: its normal is the sum over edges of the cross products, robust for
//! polygons that are not quite planar. The polygon is projected onto the axis plane the
//! normal is closest to, which keeps its orientation. A polygon the clipper cannot handle
//! (self-intersecting, far from planar, zero area, NaN vertices) falls back to the fan:
//! nothing is dropped.
use glam::{DVec2, DVec3, Vec3};

/// A polygon is clipped in its plane only when no vertex lies farther from that plane than
/// this fraction of the polygon's size.
const PLANAR: f64 = 1e-3;

/// Appends the triangles of the polygon `points` (in order) to `out`, as indices into
/// `points`, each in the polygon's winding: `points.len() - 2` of them.
pub fn triangulate(points: &[Vec3], out: &mut Vec<[usize; 3]>) {
    let n = points.len();
    if n < 3 {
        return;
    }
    if n <= 4 {
        // Triangles, and quads, keep the fan every tool gives them.
        fan(n, out);
        return;
    }
    match project(points) {
        Some(flat) if !fan_stays_inside(&flat) => {
            if let Some(tris) = ear_clip(&flat) {
                // Each triangle from its lowest corner, as a fan's are: where the clipper
                // finds the fan's own triangles (a polygon that is far from planar), they come
                // out the same.
                out.extend(tris.into_iter().map(|t| {
                    let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
                    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
                }));
                return;
            }
            fan(n, out);
        }
        _ => fan(n, out),
    }
}

fn fan(n: usize, out: &mut Vec<[usize; 3]>) {
    out.extend((1..n - 1).map(|i| [0, i, i + 1]));
}

/// The polygon in 2D, counter-clockwise seen along Newell's normal; `None` when it has no
/// area or a coordinate is not finite.
fn project(points: &[Vec3]) -> Option<Vec<DVec2>> {
    let p: Vec<DVec3> = points.iter().map(|v| v.as_dvec3()).collect();
    if p.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut normal = DVec3::ZERO;
    for (i, a) in p.iter().enumerate() {
        let b = p[(i + 1) % p.len()];
        normal += DVec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    let a = normal.abs();
    if a.max_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    // Far from planar (a folded face), "inside" means nothing: the fan.
    let unit = normal.normalize();
    let centre = p.iter().sum::<DVec3>() / p.len() as f64;
    let extent = p.iter().map(|q| q.distance(centre)).fold(0.0, f64::max);
    if p.iter()
        .any(|q| (*q - centre).dot(unit).abs() > PLANAR * extent)
    {
        return None;
    }
    // Drop the dominant axis; the two kept, in cyclic order, see the normal's side as +z.
    let (u, v, sign) = if a.x >= a.y && a.x >= a.z {
        (1, 2, normal.x)
    } else if a.y >= a.z {
        (2, 0, normal.y)
    } else {
        (0, 1, normal.z)
    };
    let flip = if sign < 0.0 { -1.0 } else { 1.0 };
    Some(p.iter().map(|q| DVec2::new(q[u], q[v] * flip)).collect())
}

/// Twice the signed area of the triangle `a b c` (positive when counter-clockwise).
fn cross(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Every triangle of the fan from vertex 0 turns left (or is flat): the polygon is
/// star-shaped around vertex 0 and the fan tiles it. True of every convex polygon.
fn fan_stays_inside(p: &[DVec2]) -> bool {
    (1..p.len() - 1).all(|i| cross(p[0], p[i], p[i + 1]) >= 0.0)
}

/// Ear clipping of a simple counter-clockwise polygon; `None` when no ear is found (the
/// polygon intersects itself).
fn ear_clip(p: &[DVec2]) -> Option<Vec<[usize; 3]>> {
    let mut left: Vec<usize> = (0..p.len()).collect();
    let mut out = Vec::with_capacity(p.len() - 2);
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (left[(k + m - 1) % m], left[k], left[(k + 1) % m]);
            cross(p[a], p[b], p[c]) > 0.0
                && left.iter().all(|&q| {
                    q == a
                        || q == b
                        || q == c
                        || p[q] == p[a]
                        || p[q] == p[b]
                        || p[q] == p[c]
                        || !inside(p[q], p[a], p[b], p[c])
                })
        })?;
        out.push([left[(ear + m - 1) % m], left[ear], left[(ear + 1) % m]]);
        left.remove(ear);
    }
    out.push([left[0], left[1], left[2]]);
    Some(out)
}

/// `q` in the closed counter-clockwise triangle `a b c`.
fn inside(q: DVec2, a: DVec2, b: DVec2, c: DVec2) -> bool {
    cross(a, b, q) >= 0.0 && cross(b, c, q) >= 0.0 && cross(c, a, q) >= 0.0
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    fn tris(points: &[[f32; 3]]) -> Vec<[usize; 3]> {
        let p: Vec<Vec3> = points.iter().map(|&v| Vec3::from(v)).collect();
        let mut out = Vec::new();
        triangulate(&p, &mut out);
        out
    }

    /// Checks that the triangles `t` of the polygon `points` (in the xy plane) cover exactly
    /// its area, each counter-clockwise with its centroid inside (even-odd rule).
    fn check_inside(points: &[[f32; 3]], t: &[[usize; 3]]) {
        check_cover(points, points, t);
    }

    /// As [`check_inside`], with the triangles indexing `vertices` (a loader's numbering).
    pub(in crate::mesh) fn check_cover(
        points: &[[f32; 3]],
        vertices: &[[f32; 3]],
        t: &[[usize; 3]],
    ) {
        let v: Vec<DVec2> = vertices
            .iter()
            .map(|v| DVec2::new(v[0] as f64, v[1] as f64))
            .collect();
        let p: Vec<DVec2> = points
            .iter()
            .map(|v| DVec2::new(v[0] as f64, v[1] as f64))
            .collect();
        let poly: f64 = (0..p.len())
            .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
            .sum();
        let sum: f64 = t.iter().map(|&[a, b, c]| cross(v[a], v[b], v[c])).sum();
        assert!((poly - sum).abs() < 1e-9, "areas {poly} vs {sum}: {t:?}");
        for &[a, b, c] in t {
            assert!(
                cross(v[a], v[b], v[c]) > 0.0,
                "{t:?}: a flipped or flat triangle"
            );
            let g = (v[a] + v[b] + v[c]) / 3.0;
            let mut crossings = 0;
            for i in 0..p.len() {
                let (u, v) = (p[i], p[(i + 1) % p.len()]);
                if (u.y > g.y) != (v.y > g.y) && g.x < u.x + (g.y - u.y) / (v.y - u.y) * (v.x - u.x)
                {
                    crossings += 1;
                }
            }
            assert_eq!(
                crossings % 2,
                1,
                "{t:?}: the triangle {a} {b} {c} is outside"
            );
        }
    }

    /// An L-shaped face whose fan (from vertex 0) would cover the missing square.
    pub(in crate::mesh) const L_SHAPE: [[f32; 3]; 6] = [
        [2.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, 2.0, 0.0],
        [0.0, 2.0, 0.0],
        [0.0, 0.0, 0.0],
    ];
    /// A wall 4 wide and 2 high with a notch 1 wide and 1 deep cut from its top.
    pub(in crate::mesh) const NOTCHED_WALL: [[f32; 3]; 8] = [
        [0.0, 0.0, 0.0],
        [4.0, 0.0, 0.0],
        [4.0, 2.0, 0.0],
        [2.5, 2.0, 0.0],
        [2.5, 1.0, 0.0],
        [1.5, 1.0, 0.0],
        [1.5, 2.0, 0.0],
        [0.0, 2.0, 0.0],
    ];

    #[test]
    fn convex_polygons_keep_their_fan() {
        let hexagon = [
            [1.0, 0.0, 0.0],
            [2.0, 0.5, 0.0],
            [2.0, 1.5, 0.0],
            [1.0, 2.0, 0.0],
            [0.0, 1.5, 0.0],
            [0.0, 0.5, 0.0],
        ];
        assert_eq!(
            tris(&hexagon),
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]
        );
        assert_eq!(tris(&hexagon[..3]), vec![[0, 1, 2]]);
    }

    #[test]
    fn an_l_shaped_face_stays_inside_itself() {
        // The fan from vertex 1 (the reflex corner is vertex 4) would cover the missing square.
        let l = L_SHAPE;
        let t = tris(&l);
        assert_eq!(t.len(), 4);
        check_inside(&l, &t);
        // Rotated in its list, so that the fan vertex is the reflex one, and the other way.
        for shift in 0..l.len() {
            let r: Vec<[f32; 3]> = (0..l.len()).map(|i| l[(i + shift) % l.len()]).collect();
            check_inside(&r, &tris(&r));
        }
    }

    #[test]
    fn a_wall_with_a_notch_stays_inside_itself_in_any_plane() {
        // A wall 4 wide and 2 high with a notch 1 wide and 1 deep cut from its top.
        let wall = NOTCHED_WALL;
        let t = tris(&wall);
        assert_eq!(t.len(), 6);
        check_inside(&wall, &t);
        // The same wall standing in the yz plane, and seen from behind (reversed): the same
        // triangles, by index, for the same polygon.
        let yz: Vec<[f32; 3]> = wall.iter().map(|v| [0.0, v[0], v[1]]).collect();
        assert_eq!(tris(&yz), t);
        let back: Vec<[f32; 3]> = wall.iter().rev().map(|v| [v[0], v[1], 0.0]).collect();
        let tb = tris(&back);
        assert_eq!(tb.len(), 6);
        let unflipped: Vec<[f32; 3]> = back.iter().map(|v| [-v[0], v[1], 0.0]).collect();
        check_inside(&unflipped, &tb);
    }

    #[test]
    fn degenerate_polygons_fall_back_to_the_fan() {
        let line = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        assert_eq!(tris(&line), vec![[0, 1, 2], [0, 2, 3]]);
        let nan = [
            [0.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        assert_eq!(tris(&nan).len(), 2);
        // A folded pentagon (trimesh's polygonfaces.obj): not planar, so the fan.
        let folded = [
            [-1.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 0.0, -1.0],
            [-1.0, 0.0, -1.0],
            [0.0, 1.0, -1.0],
        ];
        assert_eq!(tris(&folded), vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        // A bow tie intersects itself: no ear everywhere, so the fan, still n − 2 triangles.
        let bow = [
            [0.0, 0.0, 0.0],
            [2.0, 2.0, 0.0],
            [2.0, 0.0, 0.0],
            [1.0, 3.0, 0.0],
            [0.0, 2.0, 0.0],
        ];
        assert_eq!(tris(&bow).len(), 3);
    }
}
