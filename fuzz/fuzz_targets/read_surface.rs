//! STL (ASCII and binary) and OFF bytes → reader → cleaning: never a panic. The first byte picks the format.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else { return };
    let name = if pick % 2 == 0 { "f.stl" } else { "f.off" };
    if let Ok(raw) = crossframe::io::read_surface_bytes(name, rest) {
        let _ = crossframe::geometry::surface::clean_surface(raw);
    }
});
