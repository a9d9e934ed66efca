//! Any fragment → share-link decoder: never a panic; what decodes re-encodes and decodes to the same scene.
#![no_main]
use crossframe::viewer::share::{decode_share_fragment, encode_share_fragment};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(scene) = decode_share_fragment(text) {
        if let Ok(again) = encode_share_fragment(&scene) {
            let back = decode_share_fragment(&again).expect("an encoded scene decodes");
            assert_eq!(back.model, scene.model);
            assert_eq!(back.tets, scene.tets);
            assert_eq!(back.hidden_layers, scene.hidden_layers);
        }
    }
});
