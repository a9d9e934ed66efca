//! Mesh readers and the field file (native).
#![cfg(not(target_arch = "wasm32"))]

use crossframe::generate::box_mesh;
use crossframe::io::{self, FieldFile, ReadError};
use glam::DVec3;

const CUBE_VERTICES: &str = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
const CUBE_TETS: [[u32; 4]; 6] = [[1, 2, 4, 8], [1, 2, 8, 6], [1, 3, 8, 4], [1, 3, 7, 8], [1, 5, 6, 8], [1, 5, 8, 7]];

fn medit_cube(dialect_b: bool) -> String {
    let mut s = String::new();
    if dialect_b {
        // Leading blanks, Dimension and 3 on separate lines, CRLF.
        s.push_str(" MeshVersionFormatted 1\r\n Dimension\r\n 3\r\n Vertices\r\n 8\r\n");
        for l in CUBE_VERTICES.lines() {
            s.push_str(&format!("  {l} 7\r\n"));
        }
        s.push_str(" Tetrahedra\r\n 6\r\n");
        for t in CUBE_TETS {
            s.push_str(&format!("  {} {} {} {} 1\r\n", t[0], t[1], t[2], t[3]));
        }
        s.push_str(" End\r\n");
    } else {
        s.push_str("MeshVersionFormatted 2\nDimension 3\n# a comment\nVertices\n8\n");
        for l in CUBE_VERTICES.lines() {
            s.push_str(&format!("{l} 0\n"));
        }
        s.push_str("Edges\n1\n1 2 0\nTriangles\n2\n1 2 3 0\n1 2 4 0\nTetrahedra\n6\n");
        for t in CUBE_TETS {
            s.push_str(&format!("{}\t{} {} {} 0\n", t[0], t[1], t[2], t[3]));
        }
        s.push_str("Corners\n1\n1\nEnd\n");
    }
    s
}

#[test]
fn medit_reads_both_dialects_and_gzip() {
    for dialect in [false, true] {
        let m = io::read_tet_mesh_bytes("cube.mesh", medit_cube(dialect).as_bytes()).expect("medit");
        assert_eq!(m.vertices.len(), 8);
        assert_eq!(m.tets.len(), 6);
        assert_eq!(m.tets[0], [0, 1, 3, 7]);
        let (mesh, _) = m.build().expect("valid");
        assert!((mesh.total_volume - 1.0).abs() < 1e-12);
        assert_eq!(mesh.boundary_faces.len(), 12);
    }
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut gz, medit_cube(true).as_bytes()).expect("gzip");
    let bytes = gz.finish().expect("gzip");
    let m = io::read_tet_mesh_bytes("cube.mesh.gz", &bytes).expect("gz");
    assert_eq!(m.tets.len(), 6);
}

fn parse_error(name: &str, text: &str) -> (usize, String) {
    match io::read_tet_mesh_bytes(name, text.as_bytes()) {
        Err(ReadError::Parse { line, message }) => (line, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn medit_errors_name_the_line_and_refuse_impossible_counts() {
    let (line, message) =
        parse_error("x.mesh", "MeshVersionFormatted 2\nDimension 3\nVertices\n999999999999\n0 0 0 0\n");
    assert_eq!(line, 4);
    assert!(message.contains("999999999999"), "{message}");
    let (line, message) =
        parse_error("x.mesh", "MeshVersionFormatted 2\nDimension 3\nVertices\n2\n0 0 0 0\n0 zero 0 0\n");
    assert_eq!(line, 6);
    assert!(message.contains("zero"));
    let (line, _) = parse_error("x.mesh", "MeshVersionFormatted 2\nDimension 2\n");
    assert_eq!(line, 2);
    let truncated = &medit_cube(false)[..180];
    assert!(io::read_tet_mesh_bytes("x.mesh", truncated.as_bytes()).is_err());
    let (line, message) = parse_error("x.mesh", "MeshVersionFormatted 2\nDimension 3\nBogus 3\n");
    assert_eq!(line, 3);
    assert!(message.contains("Bogus"));
    // Index 0 in a 1-based file.
    let text = medit_cube(false).replace("1\t2 4 8 0", "0\t2 4 8 0");
    assert!(matches!(io::read_tet_mesh_bytes("x.mesh", text.as_bytes()), Err(ReadError::Parse { .. })));
    // Binary garbage and surfaces.
    assert!(matches!(io::read_tet_mesh_bytes("x.mesh", &[0, 1, 2, 255]), Err(ReadError::Format(_))));
    let e = io::read_tet_mesh_bytes("bunny.obj", b"v 0 0 0\n").expect_err("obj");
    assert!(e.to_string().contains("surface"));
}

#[test]
fn mesh_errors_are_reported_not_panics() {
    let mut m = io::read_tet_mesh_bytes("cube.mesh", medit_cube(false).as_bytes()).expect("medit");
    m.tets.push([0, 1, 3, 99]);
    assert!(m.clone().build().expect_err("range").to_string().contains("99"));
    m.tets.pop();
    m.tets.push(m.tets[0]);
    assert!(m.clone().build().expect_err("dup").to_string().contains("same four vertices"));
    m.tets.pop();
    m.tets.push([0, 0, 1, 2]);
    assert!(m.clone().build().expect_err("degenerate").to_string().contains("degenerate"));
    m.tets.pop();
    // A face in three tets: add a point below face (0,1,3) twice over.
    m.vertices.push(DVec3::new(0.5, 0.5, -1.0));
    m.vertices.push(DVec3::new(0.6, 0.4, -2.0));
    m.tets.push([0, 1, 3, 8]);
    m.tets.push([0, 1, 3, 9]);
    assert!(m.clone().build().expect_err("non-manifold").to_string().contains("not a manifold"));
    let mut nan = io::read_tet_mesh_bytes("cube.mesh", medit_cube(false).as_bytes()).expect("medit");
    nan.vertices[2].y = f64::NAN;
    assert!(nan.build().is_err());
}

#[test]
fn inverted_tets_are_reoriented_and_reported() {
    let mut m = io::read_tet_mesh_bytes("cube.mesh", medit_cube(false).as_bytes()).expect("medit");
    m.tets[0].swap(0, 1);
    m.tets[3].swap(2, 3);
    let (mesh, report) = m.build().expect("valid");
    assert_eq!(report.reoriented_tets, 2);
    assert!(mesh.tet_volumes.iter().all(|&v| v > 0.0));
}

#[test]
fn gmsh_v2_and_v41_give_the_same_mesh() {
    let v2 = format!(
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n8\n{}$EndNodes\n$Elements\n8\n1 15 2 0 1 1\n2 2 2 0 1 1 2 3\n{}$EndElements\n",
        CUBE_VERTICES.lines().enumerate().map(|(i, l)| format!("{} {l}\n", 10 + i)).collect::<String>(),
        CUBE_TETS
            .iter()
            .enumerate()
            .map(|(i, t)| format!("{} 4 2 0 1 {} {} {} {}\n", 3 + i, t[0] + 9, t[1] + 9, t[2] + 9, t[3] + 9))
            .collect::<String>()
    );
    let nodes: String = CUBE_VERTICES.lines().map(|l| format!("{l}\n")).collect();
    let v4 = format!(
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n3 1 \"volume\"\n$EndPhysicalNames\n$Nodes\n1 8 1 8\n3 1 0 8\n1\n2\n3\n4\n5\n6\n7\n8\n{nodes}$EndNodes\n$Elements\n1 6 1 6\n3 1 4 6\n{}$EndElements\n",
        CUBE_TETS
            .iter()
            .enumerate()
            .map(|(i, t)| format!("{} {} {} {} {}\n", i + 1, t[0], t[1], t[2], t[3]))
            .collect::<String>()
    );
    let a = io::read_tet_mesh_bytes("a.msh", v2.as_bytes()).expect("v2");
    let b = io::read_tet_mesh_bytes("b.msh", v4.as_bytes()).expect("v4");
    assert_eq!(a, b);
    assert_eq!(a.tets[0], [0, 1, 3, 7]);
    let bad = v2.replace("3 4 2 0 1 10", "3 4 2 0 1 99");
    assert!(io::read_tet_mesh_bytes("a.msh", bad.as_bytes()).expect_err("missing node").to_string().contains("99"));
    let binary = v2.replace("2.2 0 8", "2.2 1 8");
    assert!(io::read_tet_mesh_bytes("a.msh", binary.as_bytes()).expect_err("binary").to_string().contains("binary"));
}

#[test]
fn tetgen_reads_zero_and_one_based_files() {
    for base in [0u32, 1] {
        let node: String = format!(
            "8 3 0 0\n{}",
            CUBE_VERTICES.lines().enumerate().map(|(i, l)| format!("{} {l}\n", i as u32 + base)).collect::<String>()
        );
        let ele: String = format!(
            "6 4 0\n{}",
            CUBE_TETS
                .iter()
                .enumerate()
                .map(|(i, t)| format!(
                    "{} {} {} {} {}\n",
                    i,
                    t[0] - 1 + base,
                    t[1] - 1 + base,
                    t[2] - 1 + base,
                    t[3] - 1 + base
                ))
                .collect::<String>()
        );
        let m = io::read_tetgen(node.as_bytes(), ele.as_bytes()).expect("tetgen");
        assert_eq!(m.tets[0], [0, 1, 3, 7]);
    }
    let e = io::read_tetgen(b"8 3 0 0\n0 0 0 0\n", b"").expect_err("truncated");
    assert!(e.to_string().contains(".node"));
}

#[test]
fn medit_write_read_round_trip() {
    let (mesh, _) = box_mesh([2, 3, 1], DVec3::ZERO, DVec3::new(1.0, 2.0, 0.5)).build().expect("box");
    let text = io::write_medit(&mesh);
    let back = io::read_medit(text.as_bytes()).expect("read back");
    assert_eq!(back.tets, mesh.tets);
    assert_eq!(back.vertices, mesh.vertices);
}

#[test]
fn field_file_round_trip_and_independent_energy() {
    use crossframe::field::optimize::{Solver, SolverParams};
    let (mesh, _) = crossframe::generate::ball_mesh(3, 2.0).build().expect("ball");
    let mut solver = Solver::new(mesh, SolverParams { max_iterations: 20, ..SolverParams::default() }).expect("solver");
    let r = solver.run_to_completion();
    let mut file = FieldFile::new(solver.mesh(), &solver.frames(), r.energy, 1e3);
    file.iterations = r.iteration;
    let text = file.to_json();
    let back = FieldFile::from_json(&text).expect("parse");
    assert!(back == file, "the field file does not round-trip exactly");
    let (m, rotations) = back.mesh_and_rotations().expect("the file's mesh and frames");
    let e = crossframe::field::energy::independent_energy(&m, &rotations, 1e3);
    assert!((e.total - r.energy.total).abs() <= 1e-9 * r.energy.total, "{} vs {}", e.total, r.energy.total);
    // Wrong format, version, shapes.
    assert!(FieldFile::from_json(&text.replace("crossframe-field", "other")).is_err());
    assert!(FieldFile::from_json(&text.replace("\"version\":1", "\"version\":2")).is_err());
    let mut short = back.clone();
    short.frames.pop();
    assert!(FieldFile::from_json(&short.to_json()).is_err());
    let mut not_rotation = back;
    not_rotation.frames[0][0] = 2.0;
    assert!(not_rotation.mesh_and_rotations().is_err());
}
