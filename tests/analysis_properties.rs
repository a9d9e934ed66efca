//! Singular edges, residuals and streamlines (§3.1) on fields whose answer is known. Native and headless Chromium.
// Tests and tools may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

use crossframe::field::analysis::{
    find_singular_edges, summarize_singular_graph, trace_streamlines, SingularEdge, SingularGraph, SingularKind,
    StreamlineParams,
};
use crossframe::field::energy::tet_smoothness_residuals;
use crossframe::field::frame::{frame_sh_of_rotation, seeded_rotation};
use crossframe::generate::box_mesh;
use glam::{DMat3, DVec3};
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_quarter_turn_around_the_z_axis_is_singular_exactly_on_the_axis() {
    let (mesh, _) = box_mesh([4, 4, 4], DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 1.0)).build().expect("box");
    // The frame turns by a quarter of the azimuth: a quarter turn around the axis, a ±1/4 singular line.
    let frames: Vec<DMat3> = (0..mesh.face_count())
        .map(|f| {
            let c = mesh.face_center(f);
            DMat3::from_rotation_z(c.y.atan2(c.x) / 4.0)
        })
        .collect();
    let singular = find_singular_edges(&mesh, &frames);
    assert_eq!(singular.len(), 4, "{singular:?}");
    for s in &singular {
        for v in s.edge {
            let p = mesh.vertices[v as usize];
            assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12, "edge off the axis: {s:?}");
        }
        assert!((s.angle - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    }
    // A smooth field (a slow twist about z, no loop) has no singular edge.
    let smooth: Vec<DMat3> =
        (0..mesh.face_count()).map(|f| DMat3::from_rotation_z(0.3 * mesh.face_center(f).x)).collect();
    assert!(find_singular_edges(&mesh, &smooth).is_empty());
    // The residual of eq. 11 is zero for a constant field and positive where the field varies.
    let constant = vec![frame_sh_of_rotation(&DMat3::from_rotation_x(0.2)); mesh.face_count()];
    assert!(tet_smoothness_residuals(&mesh, &constant).iter().all(|r| r.abs() < 1e-9));
    let twisted: Vec<_> = smooth.iter().map(frame_sh_of_rotation).collect();
    assert!(tet_smoothness_residuals(&mesh, &twisted).iter().all(|r| *r > 1e-6));
}

/// Two quarter-turn lines through the box (about x = ±½, y = 0) are two pieces from surface to surface, as long as
/// the box is high; a smooth field has an empty graph.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_singular_graph_of_two_straight_lines_is_two_pieces_ending_on_the_surface() {
    let (mesh, _) = box_mesh([4, 4, 4], DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 1.5)).build().expect("box");
    let frames: Vec<DMat3> = (0..mesh.face_count())
        .map(|f| {
            let c = mesh.face_center(f);
            DMat3::from_rotation_z((c.y.atan2(c.x - 0.5) + c.y.atan2(c.x + 0.5)) / 4.0)
        })
        .collect();
    let singular = find_singular_edges(&mesh, &frames);
    let graph = summarize_singular_graph(&mesh, &singular);
    assert_eq!(
        (graph.edges, graph.components, graph.junctions, graph.interior_ends, graph.boundary_vertices),
        (8, 2, 0, 0, 4),
        "{graph:?} {singular:?}"
    );
    assert!((graph.length - 3.0).abs() < 1e-12, "{graph:?}");
    assert_eq!(summarize_singular_graph(&mesh, &[]), SingularGraph::default());
}

/// Whatever the field, singular lines end only on the surface: no interior vertex has exactly one singular edge
/// (the transitions compose inside every tet). Random fields (seeded), from nearly smooth to uncorrelated, on a
/// lattice box; the pairwise matching of §3.1 fails this (12 interior ends already at the least noise).
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn singular_lines_of_any_field_end_only_on_the_surface() {
    let (mesh, _) = box_mesh([5, 5, 5], DVec3::ZERO, DVec3::ONE).build().expect("box");
    let mut on_boundary = vec![false; mesh.vertices.len()];
    for &f in &mesh.boundary_faces {
        for v in mesh.faces[f as usize] {
            on_boundary[v as usize] = true;
        }
    }
    for (k, noise) in [0.4, 0.8, 1.6, 3.2].into_iter().enumerate() {
        // A slow twist about z, each face node turned further by a seeded rotation scaled to `noise` radians.
        let frames: Vec<DMat3> = (0..mesh.face_count())
            .map(|f| {
                let (axis, angle) = seeded_rotation((k * 100_000 + f) as u64).to_axis_angle();
                let jitter = DMat3::from_axis_angle(axis, angle * noise / std::f64::consts::PI);
                jitter * DMat3::from_rotation_z(0.5 * mesh.face_center(f).x)
            })
            .collect();
        let singular = find_singular_edges(&mesh, &frames);
        assert!(!singular.is_empty(), "noise {noise}: no singular edge, nothing tested");
        let mut degree = vec![0usize; mesh.vertices.len()];
        for s in &singular {
            for v in s.edge {
                degree[v as usize] += 1;
            }
        }
        let ends = (0..degree.len()).filter(|&v| degree[v] == 1 && !on_boundary[v]).count();
        assert_eq!(ends, 0, "noise {noise}: {} singular edges, {ends} interior ends", singular.len());
        assert_eq!(summarize_singular_graph(&mesh, &singular).interior_ends, 0);
    }
}

/// Singular edges depend on cross-frames, not on the representatives given: turning every face node's frame by its
/// own (seeded) one of the 24 cube rotations leaves the same edges with the same angles.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn singular_edges_do_not_depend_on_the_representatives() {
    let (mesh, _) = box_mesh([5, 5, 5], DVec3::ZERO, DVec3::ONE).build().expect("box");
    let group = crossframe::field::frame::cube_group();
    for (k, noise) in [0.4, 1.6].into_iter().enumerate() {
        let frames: Vec<DMat3> = (0..mesh.face_count())
            .map(|f| {
                let (axis, angle) = seeded_rotation((k * 100_000 + f) as u64).to_axis_angle();
                DMat3::from_axis_angle(axis, angle * noise / std::f64::consts::PI)
                    * DMat3::from_rotation_z(0.5 * mesh.face_center(f).x)
            })
            .collect();
        let others: Vec<DMat3> = frames
            .iter()
            .enumerate()
            .map(|(f, r)| *r * group[(seeded_rotation(7_000_000 + f as u64).x.abs() * 24.0) as usize % 24])
            .collect();
        let changed = frames.iter().zip(&others).filter(|(a, b)| !a.abs_diff_eq(**b, 1e-9)).count();
        assert!(changed > mesh.face_count() / 2, "{changed} representatives changed");
        let (a, b) = (find_singular_edges(&mesh, &frames), find_singular_edges(&mesh, &others));
        assert!(!a.is_empty());
        assert_eq!(a.len(), b.len(), "noise {noise}");
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.edge, y.edge, "noise {noise}");
            assert!((x.angle - y.angle).abs() < 1e-9, "noise {noise}: {x:?} vs {y:?}");
        }
    }
}

/// The quarter-turn singular edge between the lattice vertices at `a` and `b` of a box mesh.
fn lattice_edge(mesh: &crossframe::TetMesh, a: DVec3, b: DVec3) -> SingularEdge {
    let at = |p: DVec3| mesh.vertices.iter().position(|v| (*v - p).length() < 1e-12).expect("lattice vertex") as u32;
    let (u, v) = (at(a), at(b));
    SingularEdge { edge: [u.min(v), u.max(v)], angle: std::f64::consts::FRAC_PI_2, kind: SingularKind::Valence3 }
}

/// Junctions and interior ends, on edge sets given by hand: a three-armed star around an interior vertex (one piece,
/// one junction, three interior ends), and a path from the surface that stops inside (one interior end).
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_singular_graph_counts_junctions_and_ends() {
    let (mesh, _) = box_mesh([4, 4, 4], DVec3::ZERO, DVec3::ONE).build().expect("box");
    let edge = |a: DVec3, b: DVec3| lattice_edge(&mesh, a, b);
    let c = DVec3::splat(0.5);
    let star = [edge(c, c + DVec3::X * 0.25), edge(c, c + DVec3::Y * 0.25), edge(c, c + DVec3::Z * 0.25)];
    let g = summarize_singular_graph(&mesh, &star);
    assert_eq!((g.components, g.junctions, g.interior_ends, g.boundary_vertices), (1, 1, 3, 0), "{g:?}");
    assert!((g.length - 0.75).abs() < 1e-12);
    let path = [edge(DVec3::new(0.5, 0.5, 0.0), DVec3::new(0.5, 0.5, 0.25)), edge(DVec3::new(0.5, 0.5, 0.25), c)];
    let g = summarize_singular_graph(&mesh, &path);
    assert_eq!((g.components, g.junctions, g.interior_ends, g.boundary_vertices), (1, 0, 1, 1), "{g:?}");
}

/// The structure figures on edge sets given by hand: a line through a box from face to face (one piece, two edges and
/// two vertices on the surface, not short), a ring inside (one closed loop, nothing on the surface), and a stub on the
/// boundary (one short piece touching the surface).
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_singular_graph_counts_loops_short_pieces_and_surface_contacts() {
    let (mesh, _) = box_mesh([4, 4, 4], DVec3::ZERO, DVec3::ONE).build().expect("box");
    let edge = |a: DVec3, b: DVec3| lattice_edge(&mesh, a, b);
    let line: Vec<SingularEdge> = (0..4)
        .map(|k| edge(DVec3::new(0.5, 0.5, 0.25 * k as f64), DVec3::new(0.5, 0.5, 0.25 * (k + 1) as f64)))
        .collect();
    let g = summarize_singular_graph(&mesh, &line);
    assert_eq!((g.components, g.touching_edges, g.boundary_vertices), (1, 2, 2), "{g:?}");
    assert_eq!((g.short_components, g.short_touching_components, g.closed_loops, g.interior_ends), (0, 0, 0, 0));
    // A square ring at z = 0.5 through (0.25 | 0.5 | 0.75)², eight edges, all inside.
    let corners =
        [(0.25, 0.25), (0.5, 0.25), (0.75, 0.25), (0.75, 0.5), (0.75, 0.75), (0.5, 0.75), (0.25, 0.75), (0.25, 0.5)];
    let p = |(x, y): (f64, f64)| DVec3::new(x, y, 0.5);
    let ring: Vec<SingularEdge> = (0..8).map(|k| edge(p(corners[k]), p(corners[(k + 1) % 8]))).collect();
    let g = summarize_singular_graph(&mesh, &ring);
    assert_eq!((g.components, g.closed_loops, g.touching_edges, g.boundary_vertices, g.junctions), (1, 1, 0, 0, 0));
    assert!((g.length - 2.0).abs() < 1e-12 && g.short_components == 0);
    // Both together, and a one-edge stub on the bottom face.
    let stub = edge(DVec3::new(0.25, 0.75, 0.0), DVec3::new(0.25, 0.75, 0.25));
    let all: Vec<SingularEdge> = line.iter().chain(&ring).copied().chain([stub]).collect();
    let g = summarize_singular_graph(&mesh, &all);
    // The line crosses the ring's plane at (0.5, 0.5), which the ring does not pass through: separate pieces.
    assert_eq!((g.components, g.closed_loops, g.short_components, g.short_touching_components), (3, 1, 1, 1), "{g:?}");
    assert_eq!((g.touching_edges, g.boundary_vertices), (3, 3));
}

/// A hand-made field with one quarter-turn singular line: frames turning about z by ±¼ of the polar angle around a
/// vertical axis through the box. Its singular edges form one piece from the bottom face to the top face (two
/// surface points, no closed loop, no short piece), all of valence 3 for +¼ (the frame turns counterclockwise along a
/// counterclockwise loop) and of valence 5 for −¼, whichever way each edge's vertices are numbered.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_quarter_turn_line_through_a_box_is_one_piece_with_two_surface_points() {
    let raw = box_mesh([8, 8, 4], DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 1.0));
    let axis = glam::DVec2::new(0.07, 0.04);
    // As built, and turned upside down (a half turn about x: the same vertex numbering, so every edge's
    // `edge[0] → edge[1]` now points the other way along the line), the field turned with it.
    for flip in [DMat3::IDENTITY, DMat3::from_rotation_x(std::f64::consts::PI)] {
        let mut turned = raw.clone();
        for v in &mut turned.vertices {
            *v = flip * *v;
        }
        let (mesh, _) = turned.build().expect("box");
        for quarter in [0.25, -0.25] {
            let frames: Vec<glam::DMat3> = (0..mesh.face_count())
                .map(|f| {
                    let c = flip.transpose() * mesh.face_center(f);
                    let d = glam::DVec2::new(c.x, c.y) - axis;
                    flip * glam::DMat3::from_rotation_z(quarter * libm::atan2(d.y, d.x))
                })
                .collect();
            let singular = find_singular_edges(&mesh, &frames);
            let g = summarize_singular_graph(&mesh, &singular);
            assert!(g.edges >= 4, "{g:?}");
            assert_eq!((g.components, g.boundary_vertices, g.closed_loops, g.short_components), (1, 2, 0, 0), "{g:?}");
            assert_eq!((g.junctions, g.interior_ends), (0, 0), "{g:?}");
            let expected = if quarter > 0.0 { SingularKind::Valence3 } else { SingularKind::Valence5 };
            for e in &singular {
                assert!((e.angle - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "a quarter turn: {e:?}");
                assert_eq!(e.kind, expected, "{e:?}");
            }
            let n = singular.len();
            let counts = (g.valence3_edges, g.valence5_edges, g.other_edges);
            assert_eq!(counts, if quarter > 0.0 { (n, 0, 0) } else { (0, n, 0) });
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn streamlines_of_the_identity_field_are_straight_to_the_boundary() {
    let (mesh, _) = box_mesh([5, 5, 5], DVec3::ZERO, DVec3::ONE).build().expect("box");
    // Any representative per node: the tracer must align them itself.
    let group = crossframe::field::frame::cube_group();
    let frames: Vec<DMat3> = (0..mesh.face_count()).map(|f| group[(f * 7) % 24]).collect();
    let seed = DVec3::new(0.5, 0.45, 0.55);
    let lines = trace_streamlines(&mesh, &frames, seed, &StreamlineParams::default());
    assert_eq!(lines.len(), 6);
    // From the seed's tet, found once, the same lines (what the page traces with every field).
    let tet = crossframe::field::analysis::locate_point(&mesh, seed).expect("inside");
    let again =
        crossframe::field::analysis::trace_streamlines_from(&mesh, &frames, seed, tet, &StreamlineParams::default());
    assert_eq!(
        again.iter().map(|l| &l.points).collect::<Vec<_>>(),
        lines.iter().map(|l| &l.points).collect::<Vec<_>>()
    );
    let mut ends: Vec<DVec3> = Vec::new();
    for l in &lines {
        let first = DVec3::from_array(l.points[0]);
        let last = DVec3::from_array(*l.points.last().expect("points"));
        assert!((first - seed).length() < 1e-12);
        // Straight: every point stays on the line through the seed along the end direction.
        let dir = (last - first).normalize();
        for p in &l.points {
            let q = DVec3::from_array(*p) - first;
            assert!((q - dir * q.dot(dir)).length() < 1e-9);
        }
        // Ends on the boundary.
        let on_boundary = [last.x, last.y, last.z].iter().any(|c| c.abs() < 1e-9 || (c - 1.0).abs() < 1e-9);
        assert!(on_boundary, "{last:?}");
        ends.push(dir);
    }
    // The six directions are ±x, ±y, ±z.
    for axis in [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X, -DVec3::Y, -DVec3::Z] {
        assert!(ends.iter().any(|d| d.dot(axis) > 1.0 - 1e-9), "{axis:?} missing");
    }
    assert!(trace_streamlines(&mesh, &frames, DVec3::splat(2.0), &StreamlineParams::default()).is_empty());
}
