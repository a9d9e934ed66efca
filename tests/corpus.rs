//! Every file of `tests/corpus/` through the CLI: `ok-*` files give a mesh (with warnings where something was
//! fixed), `bad-*` files a message naming the problem and a non-zero exit; none panics or hangs. Native only.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn run(path: &std::path::Path) -> (bool, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_crossframe"))
        .args(["info", path.to_str().unwrap_or_default(), "--tets", "2000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run crossframe");
    let start = Instant::now();
    loop {
        if let Some(_status) = child.try_wait().expect("wait") {
            break;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("{} hangs (over 60 s)", path.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn every_corpus_file_gives_a_mesh_or_a_message() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut files: Vec<_> = std::fs::read_dir(&dir).expect("corpus").filter_map(|e| e.ok()).map(|e| e.path()).collect();
    files.sort();
    assert!(files.len() >= 30, "the corpus has {} files", files.len());
    let mut warned = 0;
    for path in &files {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        let (ok, out, err) = run(path);
        assert!(!err.contains("panicked"), "{name} panicked: {err}");
        if name.starts_with("ok-") {
            assert!(ok, "{name} was refused: {err}");
            assert!(out.contains("tets "), "{name}: {out}");
            warned += err.contains("warning:") as usize;
        } else {
            assert!(name.starts_with("bad-"), "{name}: corpus files are ok-* or bad-*");
            assert!(!ok, "{name} was accepted: {out}");
            let message = err.trim();
            assert!(message.starts_with("crossframe: ") && message.len() > 30, "{name}: vague message '{message}'");
            assert!(message.contains(&name), "{name}: the message does not name the file: '{message}'");
        }
    }
    // Most good files needed fixing; their warnings say what was fixed.
    assert!(warned >= 8, "only {warned} ok-* files printed warnings");
}
