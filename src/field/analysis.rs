//! Field analysis (paper §3.1): singular edges, per-tet residuals (see [`crate::field::energy::tet_smoothness_residuals`]),
//! boundary alignment angles and streamlines.

use crate::field::frame;
use crate::geometry::math::PortableMath;
use crate::geometry::mesh::{TetMesh, NO_TET};
use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// An interior edge around which the field is singular.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SingularEdge {
    /// Vertex indices, ascending.
    pub edge: [u32; 2],
    /// Rotation angle (radians) of the product of transitions around the edge: π/2, 2π/3 or π.
    pub angle: f64,
    /// Its type: a quarter turn about the edge one way or the other, or anything else.
    pub kind: SingularKind,
}

/// The type of a singular edge, as a hex mesh sees it: a frame carried once around the edge, counterclockwise
/// about the direction `edge[0] → edge[1]`, comes back turned a quarter turn about the edge counterclockwise (index
/// +¼: three hexahedra meet there), clockwise (index −¼: five), or otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SingularKind {
    /// Index +¼: three hexahedra around the edge.
    Valence3,
    /// Index −¼: five hexahedra around the edge.
    Valence5,
    /// Anything else (a half turn, or a rotation not about the edge).
    Other,
}

impl SingularKind {
    /// `1` (valence 3), `2` (valence 5) or `0` (other): the code of the flat layouts.
    pub fn code(self) -> u8 {
        match self {
            SingularKind::Other => 0,
            SingularKind::Valence3 => 1,
            SingularKind::Valence5 => 2,
        }
    }

    /// The inverse of [`SingularKind::code`].
    pub fn from_code(code: u8) -> Option<SingularKind> {
        match code {
            0 => Some(SingularKind::Other),
            1 => Some(SingularKind::Valence3),
            2 => Some(SingularKind::Valence5),
            _ => None,
        }
    }
}

/// Interior edges around which the field is singular (§3.1, after CubeCover): the product of the best-matching
/// transitions around the edge's loop is not the identity.
///
/// The loop around an interior edge visits its ring of tets and, between consecutive tets, the face node they share.
/// Each tet carries a cross-frame of its own (`tet_transitions`: the projected mean of its four face nodes' SH,
/// the paper's tet frames of §5, "by simple averaging", or the first of them where they agree). Between a tet `t`
/// and each of its face nodes `f` the transition is the cube rotation `g_tf` that makes `q_f·g_tf` the
/// representative of `f`'s cross-frame nearest to `q_t` ([`frame::nearest_cube_rotation`], as
/// [`frame::best_matching_rotation`] does); a frame carried from `t` through `f` into `t'` turns by `g_t'f⁻¹·g_tf`
/// (choosing at each node the representative closest to the carried one gives exactly this, the
/// nearest-representative choice commuting with the cube group). The edge is singular when the product around its
/// loop is not the identity; its angle is that product's.
///
/// Deviation from the paper: §3.1 matches the face nodes of a tet directly, pair by pair. Those matchings need not
/// compose inside a tet (where its four face frames differ by tens of degrees, next to a singularity), and then a
/// singular line can stop inside the volume, which no field's singular line does (measured: 21 such ends on
/// sphere_101k's field at `w_init = 0.01`). Through a frame per tet (whichever frame it is) every transition between
/// two face nodes of a tet is the product of their transitions to the tet's frame, so the transitions form a
/// discrete connection and the singular edges a graph without interior ends ([`SingularGraph::interior_ends`] is
/// then zero). `frames: [n_f]`, columns = axes. Edges in parallel natively (the same list, in edge-table order, on
/// any number of threads).
pub fn find_singular_edges(mesh: &TetMesh, frames: &[DMat3]) -> Vec<SingularEdge> {
    let table = mesh.edges();
    let group = CubeGroupTable::get();
    let transitions = tet_transitions(mesh, frames, group);
    crate::parallel::filter_map_range(table.edges.len(), |e| {
        let [u, v] = table.edges[e];
        let ring = table.tets_of(e);
        let t0 = ring[0] as usize;
        let (_, mut local) = edge_faces_in_tet(mesh, t0, u, v)?;
        let start_local = local;
        let mut second = None;
        let mut product = CubeGroupTable::IDENTITY;
        let mut tet = t0;
        for _ in 0..ring.len() {
            // From `tet` through its face `local` into the tet on the face's other side.
            let face = mesh.tet_faces[tet][local] as usize;
            let ft = mesh.face_tets[face];
            let next = if ft[0] as usize == tet { ft[1] } else { ft[0] };
            if next == NO_TET {
                return None; // a boundary edge
            }
            let next = next as usize;
            let next_local = mesh.tet_faces[next].iter().position(|&f| f as usize == face)?;
            let step = group.mul(group.inverse(transitions[next][next_local]), transitions[tet][local]);
            product = group.mul(step, product);
            second.get_or_insert(next);
            tet = next;
            if tet == t0 {
                break;
            }
            let (a, b) = edge_faces_in_tet(mesh, tet, u, v)?;
            local = if a == next_local { b } else { a };
        }
        if tet != t0 || product == CubeGroupTable::IDENTITY {
            return None;
        }
        let angle = group.angle(product);
        let kind = second.map_or(SingularKind::Other, |t1| {
            let q_f0 = frames[mesh.tet_faces[t0][start_local] as usize];
            let q_t0 = crate::geometry::math::normalized_quaternion(DQuat::from_mat3(&q_f0))
                * group.quats[transitions[t0][start_local] as usize];
            quarter_turn_kind(mesh, [u, v], [t0, t1], q_t0, group.quats[product as usize], angle)
        });
        Some(SingularEdge { edge: [u, v], angle, kind })
    })
}

/// The [`SingularKind`] of a holonomy of rotation angle `angle`: `holonomy` (in the frame `q_t0` of the loop's first
/// tet, acting on the right) turned into a world rotation, its axis compared with the edge `u → v`, and the loop's
/// sense (from the first tet `tets[0]` into `tets[1]`) about that edge.
fn quarter_turn_kind(
    mesh: &TetMesh,
    [u, v]: [u32; 2],
    tets: [usize; 2],
    q_t0: DQuat,
    holonomy: DQuat,
    angle: f64,
) -> SingularKind {
    if (angle - std::f64::consts::FRAC_PI_2).abs() > 1e-6 {
        return SingularKind::Other;
    }
    let (pu, pv) = (mesh.vertices[u as usize], mesh.vertices[v as usize]);
    let edge = crate::geometry::math::normalized(pv - pu);
    let sign = if holonomy.w < 0.0 { -1.0 } else { 1.0 };
    let axis = crate::geometry::math::normalized(q_t0 * (sign * DVec3::new(holonomy.x, holonomy.y, holonomy.z)));
    let along = axis.dot(edge);
    // A singular line through a tet mesh follows a staircase of edges, each up to about 55° off the line (the
    // holonomy's axis): only the sign counts, unless the axis is nearly across the edge.
    if along.abs() < 0.2 {
        return SingularKind::Other;
    }
    let centroid = |t: usize| mesh.tets[t].iter().map(|&w| mesh.vertices[w as usize]).sum::<DVec3>() / 4.0;
    let sense = edge.dot((centroid(tets[0]) - pu).cross(centroid(tets[1]) - pu));
    if along * sense > 0.0 {
        SingularKind::Valence3
    } else {
        SingularKind::Valence5
    }
}

/// The 24 cube rotations as unit quaternions (in [`frame::cube_group`]'s order, identity first) with their
/// multiplication and inverse tables.
struct CubeGroupTable {
    quats: [DQuat; 24],
    product: [[u8; 24]; 24],
    inverse: [u8; 24],
    /// [`Self::key`] of each element and of its negation → its index.
    lookup: Vec<u8>,
}

impl CubeGroupTable {
    const IDENTITY: u8 = 0;

    fn get() -> &'static CubeGroupTable {
        static TABLE: std::sync::OnceLock<CubeGroupTable> = std::sync::OnceLock::new();
        TABLE.get_or_init(|| {
            let quats = frame::cube_group().map(|m| crate::geometry::math::normalized_quaternion(DQuat::from_mat3(&m)));
            let mut lookup = vec![u8::MAX; 7 * 7 * 7 * 7];
            for (k, q) in quats.iter().enumerate() {
                lookup[Self::key(*q)] = k as u8;
                lookup[Self::key(-*q)] = k as u8;
            }
            let mut table = CubeGroupTable { quats, product: [[0; 24]; 24], inverse: [0; 24], lookup };
            for a in 0..24 {
                for b in 0..24 {
                    table.product[a][b] = table.index_of(quats[a] * quats[b]);
                }
                table.inverse[a] = table.index_of(quats[a].conjugate());
            }
            table
        })
    }

    /// The index of the group element `q` (either sign, up to rounding: components within ~0.1 of an element's; the
    /// output of [`frame::nearest_cube_rotation`] always is one).
    fn index_of(&self, q: DQuat) -> u8 {
        self.lookup[Self::key(q)]
    }

    /// A key in `0..7⁴` from each component's nearest value in {0, ±½, ±1/√2, ±1}.
    fn key(q: DQuat) -> usize {
        let code = |c: f64| {
            let a = c.abs();
            let level = if a < 0.25 {
                0
            } else if a < 0.6 {
                1
            } else if a < 0.85 {
                2
            } else {
                3
            };
            (if c < 0.0 { 3 - level } else { 3 + level }) as usize
        };
        ((code(q.w) * 7 + code(q.x)) * 7 + code(q.y)) * 7 + code(q.z)
    }

    fn mul(&self, a: u8, b: u8) -> u8 {
        self.product[a as usize][b as usize]
    }

    fn inverse(&self, a: u8) -> u8 {
        self.inverse[a as usize]
    }

    /// Rotation angle of element `a` (radians: 0, π/2, 2π/3 or π).
    fn angle(&self, a: u8) -> f64 {
        2.0 * self.quats[a as usize].w.abs().min(1.0).pacos()
    }
}

fn quat_of(r: &DMat3) -> DQuat {
    crate::geometry::math::normalized_quaternion(DQuat::from_mat3(r))
}

/// The unit quaternion of tet `t`'s own cross-frame `q_t` (the frame [`find_singular_edges`] carries around edges):
/// where the four face nodes' cross-frames lie within [`TET_FRAMES_AGREE`] of the first one's, the first one's (any
/// frame that close to all four gives the same transitions, up to one cube rotation per tet that cancels in every
/// loop: representatives lie ≥ 90° apart); elsewhere the cross-frame nearest to the mean of their SH
/// ([`frame::project_to_cross_frame_near`], seeded by the four).
fn tet_frame_quat(mesh: &TetMesh, face_frames: &[DMat3], t: usize) -> DQuat {
    let faces = mesh.tet_faces[t].map(|f| face_frames[f as usize]);
    let q = faces.each_ref().map(quat_of);
    let agree = (0.5 * TET_FRAMES_AGREE).pcos();
    let close = (1..4).all(|l| (q[l] * frame::nearest_cube_rotation(q[l].conjugate() * q[0])).dot(q[0]).abs() >= agree);
    if close {
        return q[0];
    }
    let nodes =
        faces.map(|rotation| frame::Projection { rotation, sh: frame::frame_sh_of_rotation(&rotation), residual: 0.0 });
    let mean: crate::field::sh::Sh9 = std::array::from_fn(|i| 0.25 * nodes.iter().map(|n| n.sh[i]).sum::<f64>());
    quat_of(&frame::project_to_cross_frame_near(&mean, &nodes).rotation)
}

/// Per tet and local face `l`, the index of `g_tf` ([`find_singular_edges`]) for the tet's own cross-frame `q_t`
/// ([`tet_frame_quat`]). `frames: [n_f]` → `[n_t]`.
fn tet_transitions(mesh: &TetMesh, frames: &[DMat3], group: &CubeGroupTable) -> Vec<[u8; 4]> {
    let mut out = vec![[0u8; 4]; mesh.tets.len()];
    crate::parallel::for_each_chunk(&mut out, 1, |first, chunk| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let t = first + k;
            let q_t = tet_frame_quat(mesh, frames, t);
            *slot = mesh.tet_faces[t].map(|f| {
                let q_f = quat_of(&frames[f as usize]);
                group.index_of(frame::nearest_cube_rotation(q_f.conjugate() * q_t))
            });
        }
    });
    out
}

/// Largest angle (radians) between a tet's first face node's cross-frame and the others' at which
/// [`find_singular_edges`] takes the first one as the tet's frame (20°: any frame within 25° of the first one's is
/// then within 45° of a representative of each, so matched to all four the same way).
const TET_FRAMES_AGREE: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// Pieces of at most this many edges are "short" ([`SingularGraph::short_components`]): a line a hex mesh cannot
/// follow, where a field meant to be meshed should have none (the usual signature of a field that twists in the
/// first layer of tets to stay aligned on the boundary).
pub const SHORT_PIECE_EDGES: usize = 3;

/// The graph the singular edges form (§3.1, Fig. 6): how many pieces, where they branch, where they meet the surface,
/// and how long they are — the structure a count of edges does not show (one long singular line, or many short ones
/// hugging the boundary, can have the same count; the count also grows with the mesh resolution, the length not).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SingularGraph {
    /// Singular edges.
    pub edges: usize,
    /// Singular edges with a vertex on the boundary.
    pub touching_edges: usize,
    /// Connected pieces (edges sharing a vertex are connected).
    pub components: usize,
    /// Pieces of at most [`SHORT_PIECE_EDGES`] edges.
    pub short_components: usize,
    /// Short pieces with a vertex on the boundary.
    pub short_touching_components: usize,
    /// Pieces that are closed loops inside the volume: every vertex on two of its edges, none on the boundary.
    pub closed_loops: usize,
    /// Vertices where three or more singular edges meet.
    pub junctions: usize,
    /// Interior vertices with a single singular edge. A singular line cannot end inside the volume, and the
    /// transitions of [`find_singular_edges`] form a discrete connection, so this is 0 wherever the tets around a
    /// vertex form a ball (a valid mesh); kept as a check (the pairwise matching of §3.1 left 5–30 per model).
    pub interior_ends: usize,
    /// Boundary vertices on singular edges: where the lines reach the surface.
    pub boundary_vertices: usize,
    /// Total length of the singular edges, in mesh units.
    pub length: f64,
    /// Edges by [`SingularKind`].
    pub valence3_edges: usize,
    pub valence5_edges: usize,
    pub other_edges: usize,
}

/// Summarizes the graph of `edges` (from [`find_singular_edges`]) on `mesh`.
pub fn summarize_singular_graph(mesh: &TetMesh, edges: &[SingularEdge]) -> SingularGraph {
    let mut on_boundary = vec![false; mesh.vertices.len()];
    for &f in &mesh.boundary_faces {
        for v in mesh.faces[f as usize] {
            on_boundary[v as usize] = true;
        }
    }
    // Degrees and a union–find over the edges' vertices, renumbered densely.
    let mut slot = std::collections::HashMap::new();
    let mut vertices: Vec<u32> = Vec::new();
    let mut degree: Vec<usize> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut length = 0.0;
    let mut touching_edges = 0;
    for e in edges {
        let [a, b] = e.edge.map(|v| {
            *slot.entry(v).or_insert_with(|| {
                vertices.push(v);
                degree.push(0);
                parent.push(parent.len());
                parent.len() - 1
            })
        });
        degree[a] += 1;
        degree[b] += 1;
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
        length += crate::geometry::math::length(mesh.vertices[e.edge[0] as usize] - mesh.vertices[e.edge[1] as usize]);
        if e.edge.iter().any(|&v| on_boundary[v as usize]) {
            touching_edges += 1;
        }
    }
    let boundary = |k: usize| on_boundary[vertices[k] as usize];
    // Per piece (by its root): edges, whether it touches the boundary, whether every vertex has degree 2.
    #[derive(Clone, Copy)]
    struct Piece {
        edges: usize,
        touching: bool,
        all_degree_two: bool,
    }
    let mut pieces: Vec<Option<Piece>> = vec![None; parent.len()];
    for k in 0..parent.len() {
        let r = root(&mut parent, k);
        let p = pieces[r].get_or_insert(Piece { edges: 0, touching: false, all_degree_two: true });
        p.touching |= boundary(k);
        p.all_degree_two &= degree[k] == 2;
    }
    for e in edges {
        let r = root(&mut parent, slot[&e.edge[0]]);
        if let Some(p) = pieces[r].as_mut() {
            p.edges += 1;
        }
    }
    let pieces: Vec<Piece> = pieces.into_iter().flatten().collect();
    let short = |p: &&Piece| p.edges <= SHORT_PIECE_EDGES;
    SingularGraph {
        edges: edges.len(),
        touching_edges,
        components: pieces.len(),
        short_components: pieces.iter().filter(short).count(),
        short_touching_components: pieces.iter().filter(short).filter(|p| p.touching).count(),
        closed_loops: pieces.iter().filter(|p| p.all_degree_two && !p.touching).count(),
        junctions: (0..degree.len()).filter(|&k| degree[k] >= 3).count(),
        interior_ends: (0..degree.len()).filter(|&k| degree[k] == 1 && !boundary(k)).count(),
        boundary_vertices: (0..degree.len()).filter(|&k| boundary(k)).count(),
        length,
        valence3_edges: edges.iter().filter(|e| e.kind == SingularKind::Valence3).count(),
        valence5_edges: edges.iter().filter(|e| e.kind == SingularKind::Valence5).count(),
        other_edges: edges.iter().filter(|e| e.kind == SingularKind::Other).count(),
    }
}

/// The local indices (into `mesh.tet_faces[tet]`) of the two faces of `tet` that contain the edge (u, v): the
/// faces opposite its other two vertices.
fn edge_faces_in_tet(mesh: &TetMesh, tet: usize, u: u32, v: u32) -> Option<(usize, usize)> {
    let verts = mesh.tets[tet];
    let mut faces = [0usize; 2];
    let mut k = 0;
    for (local, &w) in verts.iter().enumerate() {
        if w != u && w != v {
            if k == 2 {
                return None;
            }
            faces[k] = local;
            k += 1;
        }
    }
    (k == 2).then_some((faces[0], faces[1]))
}

/// Per boundary face node (in `mesh.boundary_faces` order), the angle in radians between the normal and the nearest
/// frame axis: 0 when aligned.
pub fn boundary_alignment_angles(mesh: &TetMesh, frames: &[DMat3]) -> Vec<f64> {
    mesh.boundary_faces
        .iter()
        .zip(&mesh.boundary_normals)
        .map(|(&f, n)| {
            let r = frames[f as usize];
            let c = [r.x_axis, r.y_axis, r.z_axis].iter().map(|a| a.dot(*n).abs()).fold(0.0, f64::max);
            c.clamp(0.0, 1.0).pacos()
        })
        .collect()
}

/// Options of [`trace_streamlines`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StreamlineParams {
    /// Step length relative to the mean edge length.
    pub step: f64,
    /// Longest line, relative to the bounding-box diagonal.
    pub max_length: f64,
}

impl Default for StreamlineParams {
    fn default() -> Self {
        StreamlineParams { step: 0.3, max_length: 2.0 }
    }
}

/// A traced polyline with the frame axis (0 = x, 1 = y, 2 = z of the seed's frame) it started along.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Streamline {
    pub points: Vec<[f64; 3]>,
    pub axis: u8,
    /// +1 or −1: the direction along the axis.
    pub sign: i8,
}

/// Finds the tet containing `p` (brute force; `None` outside the mesh).
pub fn locate_point(mesh: &TetMesh, p: DVec3) -> Option<usize> {
    let mut best = (f64::NEG_INFINITY, None);
    for t in 0..mesh.tets.len() {
        let l = barycentric(mesh, t, p);
        let worst = l.iter().copied().fold(f64::INFINITY, f64::min);
        if worst > best.0 {
            best = (worst, Some(t));
        }
        if worst >= 0.0 {
            return Some(t);
        }
    }
    if best.0 > -1e-9 {
        best.1
    } else {
        None
    }
}

fn barycentric(mesh: &TetMesh, t: usize, p: DVec3) -> [f64; 4] {
    let a = mesh.vertices[mesh.tets[t][0] as usize];
    let g = mesh.tet_gradients(t);
    let l1 = g[1].dot(p - a);
    let l2 = g[2].dot(p - a);
    let l3 = g[3].dot(p - a);
    [1.0 - l1 - l2 - l3, l1, l2, l3]
}

/// The field direction at `p` in tet `t` nearest to `prev`: each face node of the tet votes with its frame axis
/// closest to `prev` (sign matched), weighted by its Crouzeix–Raviart basis value clamped to ≥ 0.
fn direction_at(mesh: &TetMesh, frames: &[DMat3], t: usize, p: DVec3, prev: DVec3) -> DVec3 {
    let l = barycentric(mesh, t, p);
    let mut sum = DVec3::ZERO;
    for k in 0..4 {
        let w = (1.0 - 3.0 * l[k]).max(0.0) + 1e-6;
        let r = frames[mesh.tet_faces[t][k] as usize];
        let mut best = DVec3::ZERO;
        let mut best_dot = f64::NEG_INFINITY;
        for axis in [r.x_axis, r.y_axis, r.z_axis] {
            let d = axis.dot(prev);
            if d.abs() > best_dot {
                best_dot = d.abs();
                best = if d >= 0.0 { axis } else { -axis };
            }
        }
        sum += w * best;
    }
    sum.normalize_or(prev)
}

/// Walks from tet `t` towards `p`; returns the containing tet, or `Err(exit)` with the boundary face crossed.
fn walk(mesh: &TetMesh, mut t: usize, p: DVec3) -> Result<usize, Option<u32>> {
    for _ in 0..10_000 {
        let l = barycentric(mesh, t, p);
        let (k, worst) = l.iter().enumerate().fold((0, f64::INFINITY), |b, (k, &v)| if v < b.1 { (k, v) } else { b });
        if worst >= -1e-12 {
            return Ok(t);
        }
        let face = mesh.tet_faces[t][k];
        let ft = mesh.face_tets[face as usize];
        let next = if ft[0] as usize == t { ft[1] } else { ft[0] };
        if next == NO_TET {
            return Err(Some(face));
        }
        t = next as usize;
    }
    Err(None)
}

/// Traces the six streamlines (±x, ±y, ±z of the local frame) from `seed` (§3.1, Fig. 5), aligning each frame to
/// the previous direction while tracing (midpoint rule), until the boundary or the maximal length. Empty when the
/// seed lies outside the mesh.
pub fn trace_streamlines(mesh: &TetMesh, frames: &[DMat3], seed: DVec3, params: &StreamlineParams) -> Vec<Streamline> {
    match locate_point(mesh, seed) {
        Some(t0) => trace_streamlines_from(mesh, frames, seed, t0, params),
        None => Vec::new(),
    }
}

/// [`trace_streamlines`] from a seed already located in tet `t0` (which holds it), without the search over all
/// tets — for callers that trace from the same seeds again and again (the page, with every new field).
pub fn trace_streamlines_from(
    mesh: &TetMesh,
    frames: &[DMat3],
    seed: DVec3,
    t0: usize,
    params: &StreamlineParams,
) -> Vec<Streamline> {
    if t0 >= mesh.tets.len() {
        return Vec::new();
    }
    let (lo, hi) = mesh.bounds();
    let diag = (hi - lo).length();
    let mean_edge = mean_edge_length(mesh);
    let h = params.step * mean_edge;
    if !(h > 0.0) {
        return Vec::new();
    }
    let max_steps = ((params.max_length * diag / h).ceil() as usize).min(100_000);
    // The frame at the seed: the tet's face node with the largest CR weight.
    let l = barycentric(mesh, t0, seed);
    let k = (0..4).min_by(|&a, &b| l[a].total_cmp(&l[b])).unwrap_or(0);
    let r = frames[mesh.tet_faces[t0][k] as usize];
    let mut out = Vec::with_capacity(6);
    for (axis, dir) in [r.x_axis, r.y_axis, r.z_axis].into_iter().enumerate() {
        for sign in [1i8, -1] {
            let mut d = dir * sign as f64;
            let mut p = seed;
            let mut t = t0;
            let mut points = vec![p.to_array()];
            for _ in 0..max_steps {
                let d1 = direction_at(mesh, frames, t, p, d);
                let mid = p + 0.5 * h * d1;
                let tm = match walk(mesh, t, mid) {
                    Ok(tm) => tm,
                    Err(_) => t,
                };
                let d2 = direction_at(mesh, frames, tm, mid, d1);
                let next = p + h * d2;
                match walk(mesh, tm, next) {
                    Ok(tn) => {
                        p = next;
                        t = tn;
                        d = d2;
                        points.push(p.to_array());
                    }
                    Err(Some(face)) => {
                        // Clip to the boundary face's plane and stop.
                        let [a, b, c] = mesh.faces[face as usize].map(|i| mesh.vertices[i as usize]);
                        let n = (b - a).cross(c - a);
                        let denom = n.dot(next - p);
                        let s = if denom.abs() > 0.0 { (n.dot(a - p) / denom).clamp(0.0, 1.0) } else { 0.0 };
                        points.push((p + s * (next - p)).to_array());
                        break;
                    }
                    Err(None) => break,
                }
            }
            out.push(Streamline { points, axis: axis as u8, sign });
        }
    }
    out
}

/// Mean edge length over all tets' edges (each edge counted once per tet).
pub fn mean_edge_length(mesh: &TetMesh) -> f64 {
    let mut sum = 0.0;
    for tet in &mesh.tets {
        let p = tet.map(|i| mesh.vertices[i as usize]);
        for (a, b) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            sum += (p[a] - p[b]).length();
        }
    }
    sum / (6.0 * mesh.tets.len().max(1) as f64)
}
