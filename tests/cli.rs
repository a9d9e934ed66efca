//! The `crossframe` binary: commands, messages and exit codes (native).
#![cfg(not(target_arch = "wasm32"))]

use std::process::Command;

fn crossframe(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_crossframe")).args(args).output().expect("run crossframe");
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("crossframe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

#[test]
fn generate_solve_and_recompute_energy() {
    let mesh = temp("slab.mesh");
    let field = temp("slab.json");
    let (ok, out, err) = crossframe(&["generate", "slab", "--out", mesh.to_str().unwrap_or_default()]);
    assert!(ok, "{err}");
    assert!(out.contains("3072 tets"), "{out}");
    let (ok, out, err) = crossframe(&["info", mesh.to_str().unwrap_or_default()]);
    assert!(ok && out.contains("tets            3072"), "{out}{err}");
    let (ok, out, err) =
        crossframe(&["solve", mesh.to_str().unwrap_or_default(), "--out", field.to_str().unwrap_or_default()]);
    assert!(ok, "{err}");
    assert!(out.contains("singular edges 0") && out.contains("converged"), "{out}");
    let (ok, out, err) = crossframe(&["energy", field.to_str().unwrap_or_default()]);
    assert!(ok, "{err}");
    let rel: f64 = out.rsplit(' ').next().and_then(|s| s.trim().parse().ok()).unwrap_or(1.0);
    assert!(rel < 1e-6, "{out}");
    let text = std::fs::read_to_string(&field).expect("field file");
    assert!(text.starts_with("{\"format\":\"crossframe-field\",\"version\":1,"));
}

#[test]
fn bad_input_gives_a_message_and_a_non_zero_exit() {
    let bad = temp("bad.mesh");
    std::fs::write(&bad, "MeshVersionFormatted 2\nDimension 3\nVertices\n999999999999\n0 0 0 0\n").expect("write");
    let (ok, _, err) = crossframe(&["solve", bad.to_str().unwrap_or_default(), "--out", "/dev/null"]);
    assert!(!ok);
    assert!(err.contains("line 4") && err.contains("999999999999"), "{err}");
    let (ok, _, err) = crossframe(&["solve", "/nonexistent/x.mesh", "--out", "/dev/null"]);
    assert!(!ok && err.contains("/nonexistent/x.mesh"), "{err}");
    let obj = temp("surface.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("write");
    let (ok, _, err) = crossframe(&["solve", obj.to_str().unwrap_or_default(), "--out", "/dev/null"]);
    assert!(!ok && err.contains("no volume"), "{err}");
    let (ok, _, err) = crossframe(&["tetra", "cad-part", "--out", "/dev/null", "--tets", "0"]);
    assert!(!ok && err.contains("--tets"), "{err}");
    let (ok, _, err) = crossframe(&["solve", "box", "--out", "/dev/null", "--wa", "-1"]);
    assert!(!ok && err.contains("w_a"), "{err}");
    let (ok, _, err) = crossframe(&["solve", "box", "--out", "/dev/null", "--wa", "NaN"]);
    assert!(!ok && err.contains("w_a"), "{err}");
    let (ok, _, err) = crossframe(&["frobnicate"]);
    assert!(!ok && err.contains("unknown command"), "{err}");
}

#[test]
fn tetra_writes_a_mesh_and_reports_its_quality_and_solve_takes_a_surface() {
    let obj = temp("torus.obj");
    let mesh = temp("torus.mesh");
    let (ok, _, err) = crossframe(&["generate", "torus", "--out", obj.to_str().unwrap_or_default()]);
    assert!(ok, "{err}");
    let (ok, out, err) = crossframe(&[
        "tetra",
        obj.to_str().unwrap_or_default(),
        "--tets",
        "3000",
        "--out",
        mesh.to_str().unwrap_or_default(),
    ]);
    assert!(ok, "{err}");
    for needle in [
        "dihedral min / max",
        "volume error",
        "boundary distance",
        "feature length kept",
        "genus (input / boundary) 1 / 1",
        "inverted tets           0",
    ] {
        assert!(out.contains(needle), "no '{needle}' in {out}");
    }
    let (ok, out, err) = crossframe(&["info", mesh.to_str().unwrap_or_default()]);
    assert!(ok, "{err}");
    assert!(out.contains("tets "), "{out}");
    let (ok, out, err) = crossframe(&["solve", "sphere", "--tets", "2000", "--out", "/dev/null"]);
    assert!(ok && out.contains("converged"), "{out}{err}");
}

fn exit_code(args: &[&str]) -> Option<i32> {
    Command::new(env!("CARGO_BIN_EXE_crossframe")).args(args).output().expect("run crossframe").status.code()
}

/// Every command has its own `--help`, rejects the options of the others with exit code 2 and names its help.
#[test]
fn each_command_has_its_help_and_its_options() {
    for (command, own) in [
        ("solve", "--init-wa"),
        ("info", "--tets"),
        ("tetra", "--feature-angle"),
        ("energy", "--wa"),
        ("generate", "--out"),
        ("parameterize", "--integer"),
    ] {
        let (ok, out, err) = crossframe(&[command, "--help"]);
        assert!(ok && out.contains(&format!("crossframe {command}")) && out.contains(own), "{command}: {out}{err}");
        let (ok, out2, _) = crossframe(&["help", command]);
        assert!(ok && out2.starts_with(&format!("crossframe {command}")), "{out2}");
    }
    // Options of another command are usage errors here.
    for args in [
        &["energy", "x.json", "--tets", "10"][..],
        &["generate", "box", "--out", "/dev/null", "--wa", "3"],
        &["info", "box", "--out", "x"],
        &["tetra", "cad-part", "--out", "/dev/null", "--solver", "paper"],
        &["solve", "box", "--out", "/dev/null", "--rotations", "2"],
    ] {
        assert_eq!(exit_code(args), Some(2), "{args:?}");
        let (_, _, err) = crossframe(args);
        assert!(err.contains("invalid option") && err.contains(&format!("crossframe {} --help", args[0])), "{err}");
    }
    for args in [
        &["frobnicate"][..],
        &["solve", "box"],
        &["solve", "--out", "x.json"],
        &["solve", "box", "--wa", "-1", "--out", "x"],
        // Options the constrained initialization would silently ignore.
        &["solve", "box", "--out", "x", "--init-constrained", "--init-wa", "5"],
        &["solve", "box", "--out", "x", "--init-constrained", "--init-space", "vertices"],
        &["solve", "box", "--out", "x", "--init-constrained", "--boundary", "penalty"],
        &["solve", "box", "--out", "x", "--init-constrained", "--solver", "paper"],
        &["solve", "box", "--out", "x", "--init-wa", "10,x"],
        &["parameterize", "box"],
        &["parameterize", "box", "--out", "x", "--free", "--integer"],
        &["parameterize", "box", "--out", "x", "--size", "0"],
        &["parameterize", "box", "--out", "x", "--boundary-bend", "200"],
        &["parameterize", "--check", "x.json", "box"],
    ] {
        assert_eq!(exit_code(args), Some(2), "{args:?}");
    }
    // A command that runs and fails exits with 1.
    assert_eq!(exit_code(&["info", "/nonexistent/x.mesh"]), Some(1));
    let (ok, out, _) = crossframe(&["--version"]);
    assert!(ok && out.trim() == format!("crossframe {}", env!("CARGO_PKG_VERSION")), "{out}");
    let (ok, out, _) = crossframe(&["help"]);
    assert!(
        ok && ["solve", "info", "tetra", "parameterize", "energy", "generate"].iter().all(|c| out.contains(c)),
        "{out}"
    );
}

/// Outputs are written whole or not at all: an output that is the input (by any spelling) is refused and the input
/// is untouched; an output that cannot be created fails before the work; a failed command leaves an existing output
/// as it was; and no temporary file stays behind.
#[test]
fn outputs_are_checked_first_and_replaced_atomically() {
    let dir = temp("atomic");
    std::fs::create_dir_all(&dir).expect("dir");
    let mesh = dir.join("box.mesh");
    let (ok, _, err) = crossframe(&["generate", "box", "--out", mesh.to_str().expect("utf-8")]);
    assert!(ok, "{err}");
    let original = std::fs::read(&mesh).expect("mesh");
    let other_spelling = dir.join("..").join("atomic").join("box.mesh");
    for out in [&mesh, &other_spelling] {
        let (ok, _, err) = crossframe(&["solve", mesh.to_str().expect("utf-8"), "--out", out.to_str().expect("utf-8")]);
        assert!(!ok && err.contains("is the input"), "{err}");
        assert_eq!(std::fs::read(&mesh).expect("mesh"), original, "the input changed");
    }
    #[cfg(unix)]
    {
        let link = dir.join("link.mesh");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&mesh, &link).expect("symlink");
        let (ok, _, err) =
            crossframe(&["tetra", link.to_str().expect("utf-8"), "--out", mesh.to_str().expect("utf-8")]);
        assert!(!ok && err.contains("is the input"), "{err}");
    }
    // Not writable: fails at once, with no work done.
    let (ok, out, err) = crossframe(&["solve", "box", "--out", "/nonexistent/x.json"]);
    assert!(!ok && err.contains("cannot be written") && !out.contains("tets"), "{out}{err}");
    // A failing command keeps the old output; a successful one replaces it.
    let field = dir.join("field.json");
    std::fs::write(&field, "old").expect("write");
    let (ok, _, _) = crossframe(&[
        "solve",
        dir.join("missing.mesh").to_str().expect("utf-8"),
        "--out",
        field.to_str().expect("utf-8"),
    ]);
    assert!(!ok);
    assert_eq!(std::fs::read_to_string(&field).expect("field"), "old");
    let (ok, _, err) =
        crossframe(&["solve", mesh.to_str().expect("utf-8"), "--out", field.to_str().expect("utf-8"), "--quiet"]);
    assert!(ok, "{err}");
    assert!(std::fs::read_to_string(&field).expect("field").starts_with('{'));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // A target that is not a regular file is written directly.
    let (ok, _, err) = crossframe(&["generate", "torus", "--out", "/dev/null"]);
    assert!(ok, "{err}");
}

/// Reads are capped: a device that never ends stops at the cap with a message.
#[test]
fn an_endless_input_stops_at_the_cap() {
    if !std::path::Path::new("/dev/zero").exists() {
        eprintln!("skipped: no /dev/zero");
        return;
    }
    let (ok, _, err) = crossframe(&["info", "/dev/zero"]);
    assert!(!ok && err.contains("accepted"), "{err}");
}

/// `parameterize` from a field file and from a mesh, in both modes; `--check` agrees with the writer and refuses a
/// file whose figures were edited; bad files get a message.
#[test]
fn parameterize_writes_a_map_and_check_recomputes_it() {
    let field = temp("box-field.json");
    let (ok, _, err) = crossframe(&["solve", "box", "--out", field.to_str().unwrap_or_default(), "--quiet"]);
    assert!(ok, "{err}");
    let param = temp("box-param.json");
    let p = param.to_str().unwrap_or_default();
    for (input, mode) in [(field.to_str().unwrap_or_default(), "--free"), ("block-with-hole", "--integer")] {
        let (ok, out, err) = crossframe(&["parameterize", input, mode, "--out", p, "--quiet"]);
        assert!(ok, "{err}");
        assert!(
            out.contains("flipped tets") && out.contains("gradient error") && out.contains("seam mismatches 0"),
            "{out}"
        );
        let (ok, out, err) = crossframe(&["parameterize", "--check", p]);
        assert!(ok && out.contains("agree"), "{out}{err}");
        let text = std::fs::read_to_string(&param).expect("written");
        assert!(text.starts_with("{\"format\":\"crossframe-parameterization\",\"version\":1,"));
    }
    // The identity field on the box: an affine map, nothing flipped, every boundary face on an iso-surface.
    let (ok, out, err) = crossframe(&["parameterize", field.to_str().unwrap_or_default(), "--out", p, "-q"]);
    assert!(ok, "{err}");
    assert!(out.contains("flipped tets 0 ") && out.contains("gradient error 0.00%"), "{out}");
    // An edited figure is caught.
    let text = std::fs::read_to_string(&param).expect("written");
    let edited = temp("edited.json");
    std::fs::write(&edited, text.replacen("\"flipped_tets\":0", "\"flipped_tets\":3", 1)).expect("write");
    let (ok, _, err) = crossframe(&["parameterize", "--check", edited.to_str().unwrap_or_default()]);
    assert!(!ok && err.contains("differ"), "{err}");
    // Files that are not parameterizations.
    let (ok, _, err) = crossframe(&["parameterize", "--check", field.to_str().unwrap_or_default()]);
    assert!(!ok && err.contains("crossframe-parameterization"), "{err}");
    let garbage = temp("garbage.json");
    std::fs::write(&garbage, "{not json").expect("write");
    let (ok, _, err) = crossframe(&["parameterize", garbage.to_str().unwrap_or_default(), "--out", "/dev/null"]);
    assert!(!ok && err.contains("garbage.json") && err.contains("JSON"), "{err}");
    let (ok, _, err) = crossframe(&["parameterize", "box", "--out", "/dev/null", "--size", "1e-5"]);
    assert!(!ok && err.contains("too small"), "{err}");
}

#[test]
fn hexdom_writes_a_valid_mesh_and_its_report() {
    // The box's identity field: hexahedra only; the Medit file reads back valid.
    let mesh = temp("box-hexdom.mesh");
    let m = mesh.to_str().unwrap_or_default();
    let (ok, out, err) = crossframe(&["hexdom", "box", "--out", m, "--quiet"]);
    assert!(ok, "{err}");
    assert!(out.contains("tetrahedra 0 ") && out.contains("hex volume 100.0%") && out.contains("inverted 0"), "{out}");
    let back = crossframe::io::read_medit_mixed(&std::fs::read(&mesh).expect("written")).expect("a Medit mesh");
    assert!(back.check().is_valid() && !back.hexahedra.is_empty());
    let report = std::fs::read_to_string(mesh.with_extension("json")).expect("report written");
    assert!(report.contains("\"format\": \"crossframe-hexdom-report\"") && report.contains("\"hex_volume_share\""));
    // From an integer parameterization file, as VTK; a free one is refused, and so is a size for a file.
    let param = temp("hexdom-param.json");
    let p = param.to_str().unwrap_or_default();
    let (ok, _, err) = crossframe(&["parameterize", "cad-part", "--integer", "--out", p, "--quiet"]);
    assert!(ok, "{err}");
    let vtk = temp("cad-hexdom.vtk");
    let v = vtk.to_str().unwrap_or_default();
    let (ok, out, err) = crossframe(&["hexdom", p, "--out", v, "--quiet"]);
    assert!(ok && out.contains("non-conforming quads 0") && out.contains("open boundary edges 0"), "{out}{err}");
    let back = crossframe::io::read_vtk(&std::fs::read(&vtk).expect("written")).expect("a VTK mesh");
    assert!(back.check().is_valid() && !back.hexahedra.is_empty() && !back.pyramids.is_empty());
    let (ok, _, err) = crossframe(&["hexdom", p, "--out", v, "--size", "0.1"]);
    assert!(!ok && err.contains("--size"), "{err}");
    let (ok, _, err) = crossframe(&["parameterize", "cad-part", "--free", "--out", p, "--quiet"]);
    assert!(ok, "{err}");
    let (ok, _, err) = crossframe(&["hexdom", p, "--out", v]);
    assert!(!ok && err.contains("free parameterization"), "{err}");
    let (ok, _, err) = crossframe(&["hexdom", "box", "--out", "x.stl"]);
    assert!(!ok && err.contains(".mesh or .vtk"), "{err}");
}

/// The hardening cases of the readers and the messages, each as a small generated input.
#[test]
fn hostile_and_odd_inputs_get_clear_messages() {
    // A header that declares more vertices than any accepted mesh has, in a file long enough to pass the
    // bytes-left check: refused before anything is allocated for them.
    let many = temp("many-vertices.mesh.gz");
    {
        use std::io::Write;
        let n = crossframe::geometry::mesh::MAX_VERTICES + 1;
        let file = std::fs::File::create(&many).expect("create");
        let mut gz = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
        write!(gz, "MeshVersionFormatted 2\nDimension 3\nVertices\n{n}\n").expect("write");
        let line = b"0 0 0 0\n".repeat(1 << 16);
        for _ in 0..(n / (1 << 16) + 1) {
            gz.write_all(&line).expect("write");
        }
        gz.finish().expect("finish");
    }
    let t0 = std::time::Instant::now();
    let (ok, _, err) = crossframe(&["info", many.to_str().unwrap_or_default()]);
    assert!(!ok && err.contains("more than this build accepts"), "{err}");
    assert!(t0.elapsed().as_secs_f64() < 20.0);

    // A byte order mark before a text mesh is not part of it.
    let tet = "MeshVersionFormatted 2\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nTetrahedra\n1\n1 2 3 4 0\n";
    let bom = temp("bom.mesh");
    std::fs::write(&bom, format!("\u{feff}{tet}")).expect("write");
    let (ok, out, err) = crossframe(&["info", bom.to_str().unwrap_or_default()]);
    assert!(ok && out.contains("tets            1"), "{out}{err}");

    // Coordinates whose products overflow are named as such, not as a zero volume.
    let huge = temp("huge.mesh");
    std::fs::write(&huge, tet.replace("1 0 0 0\n0 1 0 0", "1e300 0 0 0\n0 1e300 0 0")).expect("write");
    let (ok, _, err) = crossframe(&["info", huge.to_str().unwrap_or_default()]);
    assert!(!ok && err.contains("magnitude 1e300") && !err.contains("zero volume"), "{err}");

    // A file name with a right-to-left override is printed with it escaped.
    let spoof = temp("a\u{202e}hsem.exe.mesh");
    std::fs::write(&spoof, "not a mesh").expect("write");
    let (ok, _, err) = crossframe(&["info", spoof.to_str().unwrap_or_default()]);
    assert!(!ok && err.contains("a\\u{202e}hsem") && !err.contains('\u{202e}'), "{err}");

    // Numbers in messages in exponent form, not hundreds of digits.
    let (ok, _, err) = crossframe(&["solve", "box", "--out", "/dev/null", "--wa", "-1e300"]);
    assert!(!ok && err.contains("-1e300") && err.len() < 200, "{err}");

    // Field files: a version that is not a whole number, a w_a the file cannot have, a BOM, not an object.
    let field = temp("ok-field.json");
    let (ok, _, err) = crossframe(&["solve", "box", "--out", field.to_str().unwrap_or_default(), "-q"]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&field).expect("field");
    let edited = temp("edited-field.json");
    for (from, to, expected) in
        [("\"version\":1", "\"version\":1.0", "whole number 1, not 1.0"), ("\"w_a\":1000", "\"w_a\":-5", "w_a is -5")]
    {
        assert!(text.contains(from), "{from}");
        std::fs::write(&edited, text.replacen(from, to, 1)).expect("write");
        let (ok, _, err) = crossframe(&["energy", edited.to_str().unwrap_or_default()]);
        assert!(!ok && err.contains(expected), "{to}: {err}");
    }
    std::fs::write(&edited, format!("\u{feff}{text}")).expect("write");
    let (ok, out, err) = crossframe(&["energy", edited.to_str().unwrap_or_default()]);
    assert!(ok && out.contains("relative difference"), "{err}");
    std::fs::write(&edited, "[1, 2, 3]").expect("write");
    let (ok, _, err) = crossframe(&["energy", edited.to_str().unwrap_or_default()]);
    assert!(!ok && err.contains("not one JSON object"), "{err}");
}

/// A field file is read into typed arrays after a header check that builds nothing: a file of tens of megabytes
/// needs a small multiple of its size, where a JSON tree of it needed about 32 times (the limit here is far below).
#[test]
fn a_large_field_file_is_read_in_bounded_memory() {
    let big = temp("big-field.json");
    {
        use std::io::Write;
        let mut f = std::io::BufWriter::new(std::fs::File::create(&big).expect("create"));
        write!(
            f,
            "{{\"format\":\"crossframe-field\",\"version\":1,\"vertices\":[],\"tets\":[],\"faces\":[],\"frames\":["
        )
        .expect("w");
        let frame = "[1.0000000000000002,0.0,0.0,0.0,1.0000000000000002,0.0,0.0,0.0,1.0000000000000002]";
        for k in 0..400_000 {
            if k > 0 {
                f.write_all(b",").expect("w");
            }
            f.write_all(frame.as_bytes()).expect("w");
        }
        write!(f, "],\"energy\":{{\"smooth\":0,\"align\":0,\"total\":0,\"w_a\":1000}},\"iterations\":0,\"converged\":false,\"elapsed_s\":0}}").expect("w");
    }
    let size = std::fs::metadata(&big).expect("size").len();
    assert!(size > 30_000_000, "{size}");
    // 400k frames for 0 faces: refused after a read whose peak stays a few times the file (a JSON tree: ~1 GB).
    let script = format!(
        "ulimit -v 900000; exec {} energy {}",
        env!("CARGO_BIN_EXE_crossframe"),
        big.to_str().unwrap_or_default()
    );
    let out = Command::new("sh").arg("-c").arg(&script).env("MALLOC_ARENA_MAX", "2").output().expect("sh");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("one frame per face"), "{err}");
}

/// The field does not depend on the number of threads: the torus (solved from two initializations, the second kept)
/// on one, two and three threads gives the same frames bit for bit (`RAYON_NUM_THREADS` sets the team's size too).
#[test]
fn fields_are_bit_identical_on_any_number_of_threads() {
    let hash = |threads: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_crossframe"))
            .args(["solve", "torus", "--out", "/dev/null", "--quiet"])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .expect("run crossframe");
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
        let at = text.find("frame hash ").map(|i| i + "frame hash ".len()).unwrap_or(text.len());
        let hash = text[at..].chars().take(16).collect::<String>();
        assert_eq!(hash.len(), 16, "no frame hash in {text}");
        hash
    };
    let one = hash("1");
    assert_eq!(hash("2"), one);
    assert_eq!(hash("3"), one);
}
