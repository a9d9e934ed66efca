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

/// `bench` without `--solver` runs the default and the paper's solver on each mesh, one labelled row each; with
/// options that differ from both, the label says what differs.
#[test]
fn bench_prints_the_default_and_the_paper_solver() {
    let (ok, out, err) = crossframe(&["bench", "slab", "--max-iters", "3"]);
    assert!(ok, "{err}");
    let rows: Vec<&str> = out.lines().filter(|l| l.starts_with("| slab |")).collect();
    assert_eq!(rows.len(), 2, "{out}");
    assert!(rows[0].starts_with("| slab | default |") && rows[1].starts_with("| slab | paper |"), "{out}");
    // 14 columns: mesh … singular edges.
    assert_eq!(rows[0].matches('|').count(), 15, "{}", rows[0]);
    let (ok, out, err) =
        crossframe(&["bench", "slab", "--solver", "rotation", "--boundary", "penalty", "--max-iters", "3"]);
    assert!(ok, "{err}");
    assert!(out.contains("| slab | rotation, penalty, vertices init 10 |"), "{out}");
    // Without the L-BFGS preconditioner (passed on to the per-solve process).
    let (ok, out, err) =
        crossframe(&["bench", "slab", "--solver", "rotation", "--no-precondition", "--max-iters", "3"]);
    assert!(ok, "{err}");
    assert!(out.contains("| slab | rotation γI, aligned, vertices init 10 |"), "{out}");
    // Options beside the preset's are named too.
    let (ok, out, err) = crossframe(&["bench", "slab", "--solver", "rotation", "--memory", "3", "--max-iters", "3"]);
    assert!(ok, "{err}");
    assert!(out.contains("| slab | default, memory 3 |"), "{out}");
}

/// `bench --rotations N` solves N rotated copies of each mesh besides the mesh as read (the same mesh: same tets and
/// face nodes) and adds a row of medians and ranges that lie within the rows' values.
#[test]
fn bench_rotations_add_rotated_copies_and_a_spread_row() {
    let (ok, out, err) = crossframe(&["bench", "ball", "--solver", "rotation", "--rotations", "2", "--max-iters", "4"]);
    assert!(ok, "{err}");
    let rows: Vec<Vec<&str>> = out
        .lines()
        .filter(|l| l.starts_with("| ball |"))
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert_eq!(rows.len(), 4, "{out}");
    assert_eq!(rows[0][1], "default");
    assert_eq!((rows[1][1], rows[2][1]), ("default, rotation 1", "default, rotation 2"), "{out}");
    assert_eq!(rows[3][1], "default: median (range) of 3 orientations", "{out}");
    assert!(rows.iter().all(|r| r[2] == rows[0][2] && r[3] == rows[0][3]), "{out}");
    let value = |r: &[&str], c: usize| r[c].split(' ').next().and_then(|v| v.parse::<f64>().ok());
    let energies: Vec<f64> = rows[..3].iter().filter_map(|r| value(r, 12)).collect();
    assert_eq!(energies.len(), 3, "{out}");
    let mut sorted = energies.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(rows[3][12], format!("{:.2} ({:.2}–{:.2})", sorted[1], sorted[0], sorted[2]), "{out}");
    // The rotated copies are the same problem: their energies after four iterations are within a few per cent.
    assert!(sorted[2] < 1.1 * sorted[0], "{energies:?}");
    let (ok, _, err) = crossframe(&["bench", "ball", "--rotations", "-1"]);
    assert!(!ok && err.contains("--rotations takes a whole number"), "{err}");
}
