//! A bounding-volume hierarchy over a triangle surface: closest points, segment crossings and the fast
//! generalized winding number (Jacobson et al. 2013; Barill et al. 2018, order-1 dipole expansion).

use crate::geometry::math::solid_angle;
use glam::DVec3;

const LEAF_SIZE: usize = 4;
/// Far-field accuracy parameter β of Barill et al.: a node is expanded when the query is within β times its radius.
const BETA: f64 = 2.3;

#[derive(Debug, Clone)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Children (`left`, `left + 1`) for an inner node; the triangle range `[start, start + count)` for a leaf.
    left: u32,
    start: u32,
    count: u32,
    /// Area-weighted normal sum `Σ ½(b − a)×(c − a)` and area-weighted centroid (the dipole of the far field).
    area_normal: DVec3,
    centroid: DVec3,
    radius: f64,
    area: f64,
}

/// The hierarchy; it owns a copy of the triangles' corners (`[n_t] [DVec3; 3]`, in tree order).
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    corners: Vec<[DVec3; 3]>,
    /// Original index of each triangle in tree order.
    ids: Vec<u32>,
}

/// The result of [`Bvh::closest_point`].
#[derive(Debug, Clone, Copy)]
pub struct Closest {
    pub point: DVec3,
    pub distance: f64,
    /// Index of the triangle in the input order.
    pub triangle: u32,
}

/// Closest point to `p` on triangle `(a, b, c)` (Ericson, *Real-Time Collision Detection* §5.1.5).
pub(crate) fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Closest point to `p` on segment `[a, b]`, as the parameter `t ∈ [0, 1]`.
pub(crate) fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 > 0.0 {
        ((p - a).dot(d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Where segment `p + t(q − p)`, `t ∈ [0, 1]`, crosses triangle `(a, b, c)` (Möller–Trumbore), if it does.
pub fn segment_triangle(p: DVec3, q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
    let d = q - p;
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() <= 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = p - a;
    let u = inv * s.dot(h);
    if !(-1e-12..=1.0 + 1e-12).contains(&u) {
        return None;
    }
    let qv = s.cross(e1);
    let v = inv * d.dot(qv);
    if v < -1e-12 || u + v > 1.0 + 1e-12 {
        return None;
    }
    let t = inv * e2.dot(qv);
    (0.0..=1.0).contains(&t).then_some(t)
}

fn box_distance2(p: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let d = (lo - p).max(p - hi).max(DVec3::ZERO);
    d.length_squared()
}

impl Bvh {
    /// Builds the tree (median splits on the longest axis of the centroids' box).
    pub fn new(vertices: &[DVec3], triangles: &[[u32; 3]]) -> Bvh {
        let corners: Vec<[DVec3; 3]> = triangles.iter().map(|t| t.map(|i| vertices[i as usize])).collect();
        let mut ids: Vec<u32> = (0..triangles.len() as u32).collect();
        let centers: Vec<DVec3> = corners.iter().map(|c| (c[0] + c[1] + c[2]) / 3.0).collect();
        let mut nodes = Vec::with_capacity(2 * triangles.len() / LEAF_SIZE + 2);
        nodes.push(Node {
            lo: DVec3::ZERO,
            hi: DVec3::ZERO,
            left: 0,
            start: 0,
            count: ids.len() as u32,
            area_normal: DVec3::ZERO,
            centroid: DVec3::ZERO,
            radius: 0.0,
            area: 0.0,
        });
        // Iterative build: split nodes until leaves are small.
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let (start, count) = (nodes[n].start as usize, nodes[n].count as usize);
            let range = &mut ids[start..start + count];
            if count <= LEAF_SIZE {
                continue;
            }
            let (mut clo, mut chi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for &i in range.iter() {
                clo = clo.min(centers[i as usize]);
                chi = chi.max(centers[i as usize]);
            }
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = count / 2;
            range.select_nth_unstable_by(mid, |&a, &b| {
                centers[a as usize][axis].total_cmp(&centers[b as usize][axis]).then(a.cmp(&b))
            });
            let left = nodes.len();
            for (s, c) in [(start, mid), (start + mid, count - mid)] {
                nodes.push(Node {
                    lo: DVec3::ZERO,
                    hi: DVec3::ZERO,
                    left: 0,
                    start: s as u32,
                    count: c as u32,
                    area_normal: DVec3::ZERO,
                    centroid: DVec3::ZERO,
                    radius: 0.0,
                    area: 0.0,
                });
            }
            nodes[n].left = left as u32;
            nodes[n].count = 0;
            stack.push(left);
            stack.push(left + 1);
        }
        let corners: Vec<[DVec3; 3]> = ids.iter().map(|&i| corners[i as usize]).collect();
        let mut bvh = Bvh { nodes, corners, ids };
        // Bottom-up: children are always after their parent.
        for n in (0..bvh.nodes.len()).rev() {
            let node = &bvh.nodes[n];
            let (lo, hi, an, weighted, area) = if node.count > 0 {
                let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
                let (mut an, mut weighted, mut area) = (DVec3::ZERO, DVec3::ZERO, 0.0);
                for c in &bvh.corners[node.start as usize..(node.start + node.count) as usize] {
                    for p in c {
                        lo = lo.min(*p);
                        hi = hi.max(*p);
                    }
                    let n2 = 0.5 * (c[1] - c[0]).cross(c[2] - c[0]);
                    let a = n2.length();
                    an += n2;
                    weighted += a * (c[0] + c[1] + c[2]) / 3.0;
                    area += a;
                }
                (lo, hi, an, weighted, area)
            } else {
                let (l, r) = (&bvh.nodes[node.left as usize], &bvh.nodes[node.left as usize + 1]);
                let (la, ra) = (l.area, r.area);
                (
                    l.lo.min(r.lo),
                    l.hi.max(r.hi),
                    l.area_normal + r.area_normal,
                    l.centroid * la + r.centroid * ra,
                    la + ra,
                )
            };
            let centroid = if area > 0.0 { weighted / area } else { (lo + hi) * 0.5 };
            let radius = (hi - centroid).max(centroid - lo).length();
            let node = &mut bvh.nodes[n];
            node.lo = lo;
            node.hi = hi;
            node.area_normal = an;
            node.centroid = centroid;
            node.radius = radius;
            node.area = area;
        }
        bvh
    }

    /// The triangles' corners, in tree order.
    pub(crate) fn triangle_corners(&self) -> &[[DVec3; 3]] {
        &self.corners
    }

    /// The closest point of the surface to `p`.
    pub fn closest_point(&self, p: DVec3) -> Closest {
        let mut best = Closest { point: p, distance: f64::INFINITY, triangle: u32::MAX };
        let mut best2 = f64::INFINITY;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if box_distance2(p, node.lo, node.hi) >= best2 {
                continue;
            }
            if node.count > 0 {
                for k in node.start..node.start + node.count {
                    let [a, b, c] = self.corners[k as usize];
                    let q = closest_on_triangle(p, a, b, c);
                    let d2 = (q - p).length_squared();
                    if d2 < best2 {
                        best2 = d2;
                        best = Closest { point: q, distance: 0.0, triangle: self.ids[k as usize] };
                    }
                }
            } else {
                let (l, r) = (node.left, node.left + 1);
                let dl = box_distance2(p, self.nodes[l as usize].lo, self.nodes[l as usize].hi);
                let dr = box_distance2(p, self.nodes[r as usize].lo, self.nodes[r as usize].hi);
                // Visit the nearer child first.
                if dl < dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        best.distance = best2.sqrt();
        best
    }

    /// The crossings of segment `[p, q]` with the surface, as sorted parameters `t ∈ [0, 1]`.
    pub fn segment_crossings(&self, p: DVec3, q: DVec3, out: &mut Vec<f64>) {
        out.clear();
        let (slo, shi) = (p.min(q), p.max(q));
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if node.lo.cmpgt(shi).any() || node.hi.cmplt(slo).any() {
                continue;
            }
            if node.count > 0 {
                for k in node.start..node.start + node.count {
                    let [a, b, c] = self.corners[k as usize];
                    if let Some(t) = segment_triangle(p, q, a, b, c) {
                        out.push(t);
                    }
                }
            } else {
                stack.push(node.left);
                stack.push(node.left + 1);
            }
        }
        out.sort_by(f64::total_cmp);
    }

    /// The generalized winding number at `p`: 1 inside a closed outward surface, 0 outside, about ½ on it; a
    /// smooth inside/outside indicator for open, non-manifold or self-intersecting input.
    pub fn winding_number(&self, p: DVec3) -> f64 {
        let mut total = 0.0;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            let d = node.centroid - p;
            let dist = d.length();
            if dist > BETA * node.radius {
                total += node.area_normal.dot(d) / (dist * dist * dist);
            } else if node.count > 0 {
                for k in node.start..node.start + node.count {
                    let [a, b, c] = self.corners[k as usize];
                    total += solid_angle(a - p, b - p, c - p);
                }
            } else {
                stack.push(node.left);
                stack.push(node.left + 1);
            }
        }
        total / (4.0 * std::f64::consts::PI)
    }
}
