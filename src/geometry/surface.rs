//! Triangle surfaces as read from OBJ/STL/OFF, and their cleaning before tetrahedralization.
//!
//! Shapes: `vertices: [n_v] DVec3`, `triangles: [n_t] [u32; 3]` (0-based). After [`clean_surface`] the triangles
//! are oriented consistently across manifold edges, each closed shell with its normals pointing out of the solid
//! (so a cavity's shell points into it), and the signed volume `Σ det[a, b, c]/6` is the solid's volume.

use glam::DVec3;
use thiserror::Error;

/// A surface as read: no checks yet.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawSurface {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a surface cannot be tetrahedralized.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SurfaceError {
    #[error("the surface has no faces")]
    NoFaces,
    #[error("face {face} refers to vertex {index}, but there are only {vertex_count} vertices")]
    IndexOutOfRange { face: usize, index: u32, vertex_count: usize },
    #[error("vertex {vertex} has a non-finite coordinate (NaN or infinity)")]
    NonFiniteVertex { vertex: usize },
    #[error("the coordinates are too large to compute with (the bounding box diagonal overflows)")]
    CoordinatesTooLarge,
    #[error("all {count} faces are degenerate (repeated vertices or zero area)")]
    OnlyDegenerateFaces { count: usize },
    #[error("the surface encloses no volume (it is flat, or open on all sides)")]
    NoVolume,
}

/// A cleaned surface with what cleaning did.
#[derive(Debug, Clone)]
pub struct Surface {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Volume enclosed (after orientation; positive).
    pub volume: f64,
    /// Bounding box `(min, max)` and its diagonal length.
    pub bounds: (DVec3, DVec3),
    pub diagonal: f64,
    /// Genus of the closed shells (`Σ (2 − χ)/2`), or `None` when some edge is open or non-manifold.
    pub genus: Option<i64>,
    /// Connected shells (through manifold edges).
    pub shells: usize,
    pub report: CleanReport,
}

/// Counts of what [`clean_surface`] fixed or noticed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CleanReport {
    pub welded_vertices: usize,
    pub unreferenced_vertices: usize,
    pub degenerate_faces: usize,
    pub duplicate_faces: usize,
    pub flipped_faces: usize,
    pub open_edges: usize,
    pub non_manifold_edges: usize,
    pub cavities: usize,
    pub flat_shells: usize,
}

impl CleanReport {
    /// Human-readable warnings, one per line.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let mut say = |n: usize, what: &str| {
            if n > 0 {
                w.push(format!("{n} {what}"));
            }
        };
        say(self.welded_vertices, "duplicate vertices were welded");
        say(self.unreferenced_vertices, "vertices used by no face were dropped");
        say(self.degenerate_faces, "degenerate faces (repeated vertex or zero area) were dropped");
        say(self.duplicate_faces, "duplicate faces were dropped");
        say(self.flipped_faces, "faces were flipped to a consistent outward orientation");
        say(self.open_edges, "open edges (holes): inside and outside come from the winding number");
        say(self.non_manifold_edges, "non-manifold edges (three or more faces)");
        say(self.cavities, "nested shells are treated as cavities");
        say(self.flat_shells, "shells enclose no volume and were ignored for orientation");
        w
    }
}

/// Signed volume of the triangles `Σ det[a − o, b − o, c − o]/6` about `origin`.
pub fn signed_volume(vertices: &[DVec3], triangles: &[[u32; 3]], origin: DVec3) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize] - origin);
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0
}

/// Cleans a surface: checks indices and coordinates, welds identical vertices, drops unreferenced vertices,
/// degenerate and duplicate faces, orients faces consistently across manifold edges and each shell outward (a
/// shell inside an odd number of others is a cavity and points inward), and computes volume and genus.
pub fn clean_surface(raw: RawSurface) -> Result<Surface, SurfaceError> {
    let RawSurface { vertices, triangles } = raw;
    if triangles.is_empty() {
        return Err(SurfaceError::NoFaces);
    }
    let nv = vertices.len();
    let mut report = CleanReport::default();
    let mut used = vec![false; nv];
    for (f, t) in triangles.iter().enumerate() {
        for &i in t {
            if i as usize >= nv {
                return Err(SurfaceError::IndexOutOfRange { face: f, index: i, vertex_count: nv });
            }
            used[i as usize] = true;
        }
    }
    for (v, p) in vertices.iter().enumerate() {
        if used[v] && !p.is_finite() {
            return Err(SurfaceError::NonFiniteVertex { vertex: v });
        }
    }
    report.unreferenced_vertices = used.iter().filter(|u| !**u).count();

    // Weld bit-identical positions (−0 = +0), keeping first-seen order.
    let key = |p: DVec3| [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f64::to_bits);
    let mut order: Vec<u32> = (0..nv as u32).filter(|&v| used[v as usize]).collect();
    order.sort_unstable_by(|&a, &b| key(vertices[a as usize]).cmp(&key(vertices[b as usize])).then(a.cmp(&b)));
    let mut rep = vec![u32::MAX; nv];
    let mut i = 0;
    while i < order.len() {
        let mut j = i + 1;
        while j < order.len() && key(vertices[order[j] as usize]) == key(vertices[order[i] as usize]) {
            j += 1;
        }
        for &v in &order[i..j] {
            rep[v as usize] = order[i];
        }
        report.welded_vertices += j - i - 1;
        i = j;
    }
    drop(order);
    let mut new_index = vec![u32::MAX; nv];
    let mut out_vertices = Vec::new();
    for v in 0..nv {
        if used[v] && rep[v] == v as u32 {
            new_index[v] = out_vertices.len() as u32;
            out_vertices.push(vertices[v]);
        }
    }
    let vertices = out_vertices;
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in &vertices {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let diagonal = (hi - lo).length();
    if !diagonal.is_finite() {
        return Err(SurfaceError::CoordinatesTooLarge);
    }

    // Degenerate and duplicate faces.
    let total = triangles.len();
    let area_floor = 1e-14 * diagonal * diagonal;
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(total);
    for t in &triangles {
        let t = t.map(|i| new_index[rep[i as usize] as usize]);
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || !((b - a).cross(c - a).length() > area_floor) {
            report.degenerate_faces += 1;
            continue;
        }
        faces.push(t);
    }
    if faces.is_empty() {
        return Err(SurfaceError::OnlyDegenerateFaces { count: total });
    }
    let mut sorted: Vec<([u32; 3], u32)> = faces
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let mut k = *t;
            k.sort_unstable();
            (k, f as u32)
        })
        .collect();
    sorted.sort_unstable();
    let mut keep = vec![true; faces.len()];
    for w in sorted.windows(2) {
        if w[0].0 == w[1].0 {
            keep[w[1].1 as usize] = false;
            report.duplicate_faces += 1;
        }
    }
    drop(sorted);
    let mut k = 0;
    faces.retain(|_| {
        k += 1;
        keep[k - 1]
    });

    // Edges: (min, max, face, forward?) sorted; manifold edges join two faces.
    let mut edge_keys: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(3 * faces.len());
    for (f, t) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edge_keys.push((a.min(b), a.max(b), f as u32, a < b));
        }
    }
    edge_keys.sort_unstable();
    let nf = faces.len();
    // Neighbours across manifold edges: (other face, whether the pair is consistently oriented).
    let mut adjacency: Vec<Vec<(u32, bool)>> = vec![Vec::new(); nf];
    let mut unique_edges = 0usize;
    let mut i = 0;
    while i < edge_keys.len() {
        let mut j = i + 1;
        while j < edge_keys.len() && edge_keys[j].0 == edge_keys[i].0 && edge_keys[j].1 == edge_keys[i].1 {
            j += 1;
        }
        unique_edges += 1;
        match j - i {
            1 => report.open_edges += 1,
            2 => {
                let (e0, e1) = (edge_keys[i], edge_keys[i + 1]);
                let consistent = e0.3 != e1.3;
                adjacency[e0.2 as usize].push((e1.2, consistent));
                adjacency[e1.2 as usize].push((e0.2, consistent));
            }
            _ => report.non_manifold_edges += 1,
        }
        i = j;
    }
    drop(edge_keys);

    // Consistent orientation by breadth-first search per shell.
    let mut shell = vec![u32::MAX; nf];
    let mut flip = vec![false; nf];
    let mut shells: Vec<Vec<u32>> = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for start in 0..nf {
        if shell[start] != u32::MAX {
            continue;
        }
        let id = shells.len() as u32;
        let mut members = vec![start as u32];
        shell[start] = id;
        queue.push_back(start as u32);
        while let Some(f) = queue.pop_front() {
            for &(g, consistent) in &adjacency[f as usize] {
                if shell[g as usize] == u32::MAX {
                    shell[g as usize] = id;
                    flip[g as usize] = flip[f as usize] ^ !consistent;
                    members.push(g);
                    queue.push_back(g);
                }
            }
        }
        shells.push(members);
    }
    drop(adjacency);
    for (f, t) in faces.iter_mut().enumerate() {
        if flip[f] {
            t.swap(1, 2);
        }
    }

    // Each shell outward, cavities (inside an odd number of other shells) inward.
    let shell_faces: Vec<Vec<[u32; 3]>> =
        shells.iter().map(|m| m.iter().map(|&f| faces[f as usize]).collect()).collect();
    let center = (lo + hi) * 0.5;
    let volumes: Vec<f64> = shell_faces.iter().map(|t| signed_volume(&vertices, t, center)).collect();
    let volume_floor = 1e-12 * diagonal.powi(3);
    // Nesting costs shells² × faces solid angles: checked for up to 64 shells (beyond, every shell is outward).
    let nesting_checked = shells.len() <= 64;
    let mut want_negative = vec![false; shells.len()];
    if nesting_checked && shells.len() > 1 {
        let trees: Vec<Option<crate::geometry::bvh::Bvh>> = shell_faces
            .iter()
            .enumerate()
            .map(|(o, t)| (volumes[o].abs() > volume_floor).then(|| crate::geometry::bvh::Bvh::new(&vertices, t)))
            .collect();
        for (s, tris) in shell_faces.iter().enumerate() {
            // Probes: up to 16 of the shell's face centres, spread over it. A shell lies inside another only if
            // all of them do (overlapping shells are a union, not a cavity).
            let step = tris.len().div_ceil(16).max(1);
            let probes: Vec<DVec3> = tris
                .iter()
                .step_by(step)
                .map(|t| {
                    let [a, b, c] = t.map(|i| vertices[i as usize]);
                    (a + b + c) / 3.0
                })
                .collect();
            let mut depth = 0;
            for (o, tree) in trees.iter().enumerate() {
                let Some(tree) = tree.as_ref().filter(|_| o != s) else { continue };
                let inside = probes.iter().all(|&probe| tree.winding_number(probe).abs() > 0.5);
                if inside {
                    depth += 1;
                }
            }
            want_negative[s] = depth % 2 == 1;
        }
    }
    for (s, members) in shells.iter().enumerate() {
        if !(volumes[s].abs() > volume_floor) {
            report.flat_shells += 1;
            continue;
        }
        if want_negative[s] {
            report.cavities += 1;
        }
        if (volumes[s] < 0.0) != want_negative[s] {
            for &f in members {
                faces[f as usize].swap(1, 2);
                flip[f as usize] = !flip[f as usize];
            }
        }
    }
    report.flipped_faces = flip.iter().filter(|f| **f).count();
    let volume = signed_volume(&vertices, &faces, center);
    if !(volume > volume_floor) {
        return Err(SurfaceError::NoVolume);
    }
    let genus = if report.open_edges == 0 && report.non_manifold_edges == 0 {
        // χ = V − E + F over all shells; genus = Σ(2 − χ_s)/2 = (2·shells − χ)/2.
        let chi = vertices.len() as i64 - unique_edges as i64 + nf as i64;
        Some((2 * shells.len() as i64 - chi) / 2)
    } else {
        None
    };
    Ok(Surface { vertices, triangles: faces, volume, bounds: (lo, hi), diagonal, genus, shells: shells.len(), report })
}
