//! Small surfaces made from bytes (up to 16 vertices from i8 coordinates, triangles from index bytes) → cleaning →
//! tetrahedralization at 500 tets: never a panic, and any mesh made builds with no inverted tet.
#![no_main]
use crossframe::geometry::surface::{clean_surface, RawSurface};
use crossframe::tetrahedralize::{tetrahedralize_surface, TetSize, TetraParams};
use glam::DVec3;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let nv = (data[0] % 16) as usize + 4;
    let coords = &data[1..];
    if coords.len() < 3 * nv {
        return;
    }
    let vertices: Vec<DVec3> =
        (0..nv).map(|i| DVec3::new(coords[3 * i] as i8 as f64, coords[3 * i + 1] as i8 as f64, coords[3 * i + 2] as i8 as f64)).collect();
    let rest = &coords[3 * nv..];
    let triangles: Vec<[u32; 3]> =
        rest.chunks_exact(3).take(64).map(|c| [c[0] as u32 % nv as u32, c[1] as u32 % nv as u32, c[2] as u32 % nv as u32]).collect();
    let Ok(surface) = clean_surface(RawSurface { vertices, triangles }) else { return };
    let params = TetraParams { size: TetSize::Count(500), ..TetraParams::default() };
    if let Ok(t) = tetrahedralize_surface(&surface, &params) {
        assert_eq!(t.quality.inverted_tets, 0, "inverted tets");
        t.mesh.build().expect("the tetrahedralization is a valid mesh");
    }
});
