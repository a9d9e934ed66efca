//! Share links: round trips, and refusals (bombs, bad fields, versions). Native and headless Chromium.

use crossframe::viewer::placement::GlyphPlacement;
use crossframe::viewer::share::{
    decode_share_fragment, encode_share_fragment, ShareError, SharedModel, SharedScene, MAX_FRAGMENT_CHARS,
};
use std::io::Write;
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn scene(model: SharedModel) -> SharedScene {
    SharedScene {
        model,
        tets: Some(12000),
        alignment_weight: Some(1000.0),
        init_alignment_weight: Some(100.0),
        solver: Some("paper".into()),
        camera: Some([0.7, 0.45, 2.6]),
        hidden_layers: vec!["glyphs".into()],
        clip: Some((2, 0.5)),
        cubes: true,
        checker: true,
        grid: Some(3.5),
        hexdom: true,
        view: Some("fig4".into()),
        placement: Some(GlyphPlacement::Plane { count: 250 }),
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn built_in_and_uploaded_scenes_round_trip() {
    let s = scene(SharedModel::Builtin("cad-part".into()));
    let f = encode_share_fragment(&s).expect("encode");
    assert_eq!(decode_share_fragment(&f).expect("decode"), s);
    assert_eq!(decode_share_fragment(&format!("#{f}")).expect("with #"), s);
    assert!(f.contains("solver=paper"), "{f}");
    // The default solver is the absence of the key: links without one keep opening as before.
    let plain = SharedScene {
        solver: None,
        cubes: false,
        checker: false,
        grid: None,
        hexdom: false,
        view: None,
        placement: None,
        ..s.clone()
    };
    let f = encode_share_fragment(&plain).expect("encode");
    assert!(!f.contains("solver"), "{f}");
    assert_eq!(decode_share_fragment(&f).expect("decode"), plain);
    // Frames at face nodes are the absence of the key too; the cubes of the parameterization are `glyphs=cubes`.
    assert!(!f.contains("glyphs="), "{f}");
    let cubes = encode_share_fragment(&s).expect("encode");
    assert!(cubes.contains("glyphs=cubes"), "{cubes}");
    assert!(decode_share_fragment(&cubes.replace("glyphs=cubes", "glyphs=spheres")).is_err());
    assert!(cubes.contains("checker=1") && cubes.contains("grid=3.5"), "{cubes}");
    assert!(decode_share_fragment(&cubes.replace("grid=3.5", "grid=100")).is_err());
    assert!(decode_share_fragment(&cubes.replace("checker=1", "checker=yes")).is_err());
    // The hex-dominant mesh: `hexdom=1`, absent when not shown.
    assert!(cubes.contains("hexdom=1") && !f.contains("hexdom"), "{cubes}");
    assert!(decode_share_fragment(&cubes.replace("hexdom=1", "hexdom=2")).is_err());
    // A figure view and the glyph placement: `view=fig4`, `place=plane,250`, absent by default; old links (without
    // them) open as before.
    assert!(cubes.contains("view=fig4") && cubes.contains("place=plane,250"), "{cubes}");
    assert!(!f.contains("view=") && !f.contains("place="), "{f}");
    assert!(decode_share_fragment(&cubes.replace("view=fig4", "view=fig8")).is_err());
    assert!(decode_share_fragment(&cubes.replace("place=plane,250", "place=grid,250")).is_err());
    assert!(decode_share_fragment(&cubes.replace("place=plane,250", "place=plane,99999")).is_err());
    // A count above the drawing cap (links may ask up to 4000) opens, clamped to the cap.
    let big = decode_share_fragment(&cubes.replace("place=plane,250", "place=volume,3000")).expect("clamped");
    assert_eq!(big.placement, Some(GlyphPlacement::Volume { count: crossframe::viewer::placement::MAX_DRAWN_GLYPHS }));
    for bad in ["place=plane", "place=volume,0", "place=volume,2.5", "place=all,10", "place=volume,-3"] {
        assert!(decode_share_fragment(&cubes.replace("place=plane,250", bad)).is_err(), "{bad}");
    }
    for p in [GlyphPlacement::All, GlyphPlacement::Volume { count: 900 }] {
        let with = SharedScene { placement: Some(p), ..s.clone() };
        assert_eq!(decode_share_fragment(&encode_share_fragment(&with).expect("encode")).expect("decode"), with);
    }
    let unknown = SharedScene { solver: Some("fast".into()), ..s.clone() };
    assert!(matches!(encode_share_fragment(&unknown), Err(ShareError::Field { .. })));
    let bytes: Vec<u8> = (0..5000u32).flat_map(|i| format!("v {i} {} 0\n", i % 7).into_bytes()).collect();
    let u = scene(SharedModel::Upload { name: "my part (v2).obj".into(), bytes });
    let f = encode_share_fragment(&u).expect("encode");
    assert!(f.chars().all(|c| c.is_ascii_alphanumeric() || "=&-_.~%,".contains(c)), "not URL-safe: {f}");
    assert_eq!(decode_share_fragment(&f).expect("decode"), u);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_decompression_bomb_is_refused_while_decompressing() {
    // 64 MiB of zeros compress to about 64 kB.
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    let block = vec![0u8; 1 << 20];
    for _ in 0..64 {
        e.write_all(&block).expect("compress");
    }
    let compressed = e.finish().expect("finish");
    use base64::Engine;
    let data = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(compressed);
    assert!(data.len() < MAX_FRAGMENT_CHARS);
    let f = format!("v=1&name=bomb.obj&data={data}");
    assert_eq!(decode_share_fragment(&f), Err(ShareError::Bomb));
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn bad_links_are_refused_field_by_field() {
    let long = "a".repeat(MAX_FRAGMENT_CHARS + 1);
    let cases: Vec<(&str, &str)> = vec![
        ("", "no version"),
        ("model=ball", "no version"),
        ("v=2&model=ball", "version 2"),
        ("v=1", "no model"),
        ("v=1&model=<script>", "'model'"),
        ("v=1&model=ball&tets=-5", "'tets'"),
        ("v=1&model=ball&tets=1e99", "'tets'"),
        ("v=1&model=ball&wa=NaN", "'wa'"),
        ("v=1&model=ball&cam=1,2", "'cam'"),
        ("v=1&model=ball&hide=everything", "'hide'"),
        ("v=1&model=ball&clip=3,0.5", "'clip'"),
        ("v=1&model=ball&clip=1,2", "'clip'"),
        ("v=1&model=ball&solver=fast", "'solver'"),
        ("v=1&model=ball&solver=", "'solver'"),
        ("v=1&model=ball&eval=alert(1)", "unknown field"),
        ("v=1&model=ball&model=box", "twice"),
        ("v=1&name=a.obj&data=!!!", "base64"),
        ("v=1&name=a.obj&data=AAAA", "corrupt"),
        ("v=1&name=..%2Fetc&data=AAAA", "'name'"),
        ("v=1&model=ball&name=a.obj&data=AAAA", "either"),
        (long.as_str(), "too long"),
    ];
    for (fragment, needle) in cases {
        let e = decode_share_fragment(fragment).expect_err(fragment.get(..40).unwrap_or(fragment)).to_string();
        assert!(e.contains(needle), "'{}' → '{e}', expected '{needle}'", fragment.get(..40).unwrap_or(fragment));
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn an_upload_too_large_for_a_link_is_refused_with_a_message() {
    // Incompressible bytes (a seeded xorshift): about 1.33 characters each after base64.
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    let bytes: Vec<u8> = (0..1_200_000)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    let e = encode_share_fragment(&scene(SharedModel::Upload { name: "big.obj".into(), bytes }));
    assert!(matches!(e, Err(ShareError::MeshTooLarge(_))), "{e:?}");
}
