//! Surface readers (OBJ, STL, OFF), cleaning, and the messages for bad input. Native only (reads `assets/`).

use crossframe::generate::{builtin_surface, BUILTIN_SURFACES};
use crossframe::geometry::surface::{clean_surface, RawSurface, SurfaceError};
use crossframe::io::{read_obj, read_off, read_stl, read_surface_bytes, write_obj};
use crossframe::tetrahedralize::{tetrahedralize_file, TetSize, TetraParams};

fn error_of(name: &str, bytes: &[u8]) -> String {
    match tetrahedralize_file(name, bytes, &TetraParams { size: TetSize::Count(2000), ..TetraParams::default() }) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e.to_string(),
    }
}

const CUBE_OBJ: &str = "# a unit cube with quads\nmtllib missing.mtl\no cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvn 0 0 1\nvt 0 0\nvp 0.5\ng sides\nusemtl none\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\nl 1 2\np 3\n";

#[test]
fn obj_quads_crlf_tabs_negative_indices_and_ignored_records() {
    let plain = read_obj(CUBE_OBJ.as_bytes()).expect("cube");
    assert_eq!(plain.triangles.len(), 12);
    assert_eq!(plain.vertices.len(), 8);
    let crlf = CUBE_OBJ.replace('\n', "\r\n").replace(' ', "\t");
    let other = read_obj(crlf.as_bytes()).expect("CRLF and tabs");
    assert_eq!(other, plain);
    // The same faces with relative indices (−8 is the first of the eight vertices).
    let relative = CUBE_OBJ
        .lines()
        .map(|l| {
            if let Some(rest) = l.strip_prefix("f ") {
                let idx: Vec<String> =
                    rest.split_whitespace().map(|i| (i.parse::<i64>().expect("index") - 9).to_string()).collect();
                format!("f {}", idx.join(" "))
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(read_obj(relative.as_bytes()).expect("relative"), plain);
    let s = clean_surface(plain).expect("clean");
    assert!((s.volume - 1.0).abs() < 1e-12);
    assert_eq!(s.genus, Some(0));
    assert!(s.report.warnings().is_empty(), "{:?}", s.report.warnings());
}

#[test]
fn a_triangle_soup_with_flipped_and_duplicate_faces_is_welded_and_oriented() {
    let cube = read_obj(CUBE_OBJ.as_bytes()).expect("cube");
    // Unwelded: three fresh vertices per triangle; every other face flipped; one duplicate face.
    let mut soup = RawSurface::default();
    for (k, t) in cube.triangles.iter().enumerate() {
        let base = soup.vertices.len() as u32;
        soup.vertices.extend(t.iter().map(|&i| cube.vertices[i as usize]));
        soup.triangles.push(if k % 2 == 0 { [base, base + 1, base + 2] } else { [base, base + 2, base + 1] });
    }
    soup.triangles.push(soup.triangles[0]);
    let s = clean_surface(soup).expect("clean");
    assert_eq!(s.vertices.len(), 8);
    assert_eq!(s.triangles.len(), 12);
    assert_eq!(s.report.duplicate_faces, 1);
    assert!(s.report.welded_vertices > 0 && s.report.flipped_faces > 0);
    assert!((s.volume - 1.0).abs() < 1e-12);
}

#[test]
fn ascii_and_binary_stl_and_off_read_the_same_surface() {
    let cube = read_obj(CUBE_OBJ.as_bytes()).expect("cube");
    let mut ascii = String::from("solid cube\n");
    let mut binary = vec![0u8; 80];
    binary.extend_from_slice(&(cube.triangles.len() as u32).to_le_bytes());
    for t in &cube.triangles {
        ascii.push_str("  facet normal 0 0 0\n    outer loop\n");
        binary.extend_from_slice(&[0u8; 12]);
        for &i in t {
            let p = cube.vertices[i as usize];
            ascii.push_str(&format!("      vertex {} {} {}\n", p.x, p.y, p.z));
            for c in [p.x, p.y, p.z] {
                binary.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        ascii.push_str("    endloop\n  endfacet\n");
        binary.extend_from_slice(&[0u8; 2]);
    }
    ascii.push_str("endsolid cube\n");
    let a = clean_surface(read_stl(ascii.as_bytes()).expect("ascii")).expect("clean");
    let b = clean_surface(read_stl(&binary).expect("binary")).expect("clean");
    assert_eq!(a.vertices, b.vertices);
    assert_eq!(a.triangles, b.triangles);
    // The OBJ's vertices in file order, its quads 0-based, and colours after each face (ignored).
    let mut off = String::from("OFF\n# comment\n8 6 0\n");
    for p in ["0 0 0", "1 0 0", "1 1 0", "0 1 0", "0 0 1", "1 0 1", "1 1 1", "0 1 1"] {
        off.push_str(p);
        off.push('\n');
    }
    for q in [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]] {
        off.push_str(&format!("4 {} {} {} {} 255 0 0\n", q[0], q[1], q[2], q[3]));
    }
    let o = clean_surface(read_off(off.as_bytes()).expect("off")).expect("clean");
    assert!((o.volume - 1.0).abs() < 1e-12 && (a.volume - 1.0).abs() < 1e-6);
    // Truncated binary STL and an OFF header larger than its file.
    assert!(read_stl(&binary[..200]).is_err());
    let e = read_off(b"OFF\n99999999 1 0\n0 0 0\n").expect_err("too large");
    assert!(e.to_string().contains("vertex count"), "{e}");
}

#[test]
fn bad_surfaces_get_messages_that_name_the_problem() {
    let cases: [(&str, &[u8], &str); 9] = [
        ("empty.obj", b"", "no faces"),
        ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\np 1 2 3\n", "no faces"),
        ("garbage.obj", &[0xff, 0xfe, 0x00, 0x81, b'\n', 0xc3, 0x28], "OBJ"),
        ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n", "non-finite"),
        (
            "huge.obj",
            b"v 1e308 0 0\nv -1e308 0 0\nv 0 1e308 0\nv 0 0 1e308\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n",
            "too large",
        ),
        ("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "vertex"),
        ("degenerate.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n", "degenerate"),
        ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nf 1 3 2\nf 2 3 4\n", "no volume"),
        ("notes.txt", b"hello", "expected a surface file"),
    ];
    for (name, bytes, needle) in cases {
        let e = error_of(name, bytes);
        assert!(e.contains(needle), "{name}: '{e}' does not say '{needle}'");
    }
    // A binary STL announcing ten million triangles is refused before anything is read.
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&10_000_000u32.to_le_bytes());
    let e = error_of("big.stl", &stl);
    assert!(e.contains("10000000 triangles"), "{e}");
    assert!(matches!(
        clean_surface(RawSurface { vertices: vec![], triangles: vec![[0, 1, 2]] }),
        Err(SurfaceError::IndexOutOfRange { .. })
    ));
}

#[test]
fn absurd_sizes_are_refused_with_a_message() {
    let cube = CUBE_OBJ.as_bytes();
    let too_many = TetraParams { size: TetSize::Count(usize::MAX), ..TetraParams::default() };
    assert!(tetrahedralize_file("c.obj", cube, &too_many).expect_err("refused").to_string().contains("tet count"));
    let tiny_cell = TetraParams { size: TetSize::Cell(1e-4), ..TetraParams::default() };
    let e = tetrahedralize_file("c.obj", cube, &tiny_cell).expect_err("refused").to_string();
    assert!(e.contains("tets") || e.contains("lattice"), "{e}");
    let nan_cell = TetraParams { size: TetSize::Cell(f64::NAN), ..TetraParams::default() };
    assert!(tetrahedralize_file("c.obj", cube, &nan_cell).is_err());
}

#[test]
fn the_assets_are_what_the_generator_makes() {
    for name in BUILTIN_SURFACES {
        let raw = builtin_surface(name).expect("built in");
        let path = format!("{}/assets/{name}.obj", env!("CARGO_MANIFEST_DIR"));
        let file = std::fs::read_to_string(&path).expect("asset file");
        assert_eq!(file, write_obj(&raw.vertices, &raw.triangles), "{path} differs from the generator");
        // The reader may renumber vertices: compare the triangles' corners.
        let read = read_surface_bytes(&path, file.as_bytes()).expect("readable");
        let corners = |s: &RawSurface| -> Vec<[[u64; 3]; 3]> {
            s.triangles.iter().map(|t| t.map(|i| s.vertices[i as usize].to_array().map(f64::to_bits))).collect()
        };
        assert_eq!(corners(&read), corners(&raw), "{name}: OBJ round trip");
    }
}

/// The triangle cap counts what a file really holds: indented face lines and one huge polygon are refused before any
/// triangulation (they used to pass the count of lines starting with `f`).
#[test]
fn the_triangle_cap_counts_polygons_and_indented_faces() {
    let max = crossframe::io::MAX_SURFACE_TRIANGLES;
    let mut polygon = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for k in 0..max + 3 {
        polygon.push_str(if k % 3 == 0 {
            " 1"
        } else if k % 3 == 1 {
            " 2"
        } else {
            " 3"
        });
    }
    polygon.push('\n');
    let err = error_of("big.obj", polygon.as_bytes());
    assert!(err.contains("triangles, more than"), "{err}");
    let mut indented = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for _ in 0..max / 4 + 1 {
        indented.push_str(" f 1 2 3 1 2 3\n");
    }
    let err = error_of("indented.obj", indented.as_bytes());
    assert!(err.contains("triangles, more than"), "{err}");
}
