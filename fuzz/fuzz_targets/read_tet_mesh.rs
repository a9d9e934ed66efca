//! Medit `.mesh`, Gmsh `.msh` (and gzip of either) → reader → mesh construction: never a panic. The first byte
//! picks the format.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else { return };
    let name = match pick % 3 {
        0 => "f.mesh",
        1 => "f.msh",
        _ => "f.mesh.gz",
    };
    if let Ok(raw) = crossframe::io::read_tet_mesh_bytes(name, rest) {
        if raw.tets.len() <= 20_000 {
            let _ = raw.build();
        }
    }
});
