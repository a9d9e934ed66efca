// Prints resident memory and time at each phase change of a solve (a development probe).
use crossframe::optimize::{Phase, Solver, SolverParams};
fn rss() -> String {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let get = |k: &str| {
        s.lines()
            .find(|l| l.starts_with(k))
            .map(|l| l.split_whitespace().nth(1).unwrap_or("0").parse::<f64>().unwrap_or(0.0) / 1e3)
            .unwrap_or(0.0)
    };
    format!("rss {:.0} MB, peak {:.0} MB", get("VmRSS:"), get("VmHWM:"))
}
fn main() {
    let path = std::env::args().nth(1).expect("mesh path");
    let t = std::time::Instant::now();
    let raw = crossframe::io::read_tet_mesh_file(std::path::Path::new(&path)).expect("read");
    println!("read {:.2}s {}", t.elapsed().as_secs_f64(), rss());
    let (mesh, _) = raw.build().expect("mesh");
    println!("mesh {:.2}s {}", t.elapsed().as_secs_f64(), rss());
    let mut s = Solver::new(mesh, SolverParams::default()).expect("solver");
    println!("solver {:.2}s {}", t.elapsed().as_secs_f64(), rss());
    let mut phase = s.phase();
    loop {
        let r = s.step(0.05);
        if r.phase != phase {
            println!(
                "{:?} -> {:?} at {:.2}s (cg its {}) {}",
                phase,
                r.phase,
                t.elapsed().as_secs_f64(),
                r.init_iterations,
                rss()
            );
            phase = r.phase;
        }
        if r.converged {
            println!("done it {} E {:.3}", r.iteration, r.energy.total);
            break;
        }
    }
    let _ = Phase::Done;
}
