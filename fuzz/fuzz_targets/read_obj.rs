//! OBJ bytes → reader → cleaning: never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(raw) = crossframe::io::read_obj(data) {
        let _ = crossframe::geometry::surface::clean_surface(raw);
    }
});
