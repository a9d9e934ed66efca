// Prints resident memory, live and peak heap bytes, and time at each phase change of a solve (a development probe).
use crossframe::field::optimize::{Phase, Solver, SolverParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, counting live bytes and their high-water mark.
struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}
#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn rss() -> String {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let get = |k: &str| {
        s.lines()
            .find(|l| l.starts_with(k))
            .map(|l| l.split_whitespace().nth(1).unwrap_or("0").parse::<f64>().unwrap_or(0.0) / 1e3)
            .unwrap_or(0.0)
    };
    format!(
        "rss {:.0} MB, peak {:.0} MB; heap live {:.1} MB, peak {:.1} MB",
        get("VmRSS:"),
        get("VmHWM:"),
        LIVE.load(Ordering::Relaxed) as f64 / 1e6,
        PEAK.load(Ordering::Relaxed) as f64 / 1e6
    )
}
fn main() {
    let path = std::env::args().nth(1).expect("mesh path");
    let t = std::time::Instant::now();
    let raw = crossframe::io::read_tet_mesh_file(std::path::Path::new(&path)).expect("read");
    println!("read {:.2}s {}", t.elapsed().as_secs_f64(), rss());
    let (mesh, _) = raw.build().expect("mesh");
    println!("mesh {:.2}s {}", t.elapsed().as_secs_f64(), rss());
    {
        let model = crossframe::field::energy::EnergyModel::new(&mesh, 1e3);
        println!("  energy model alone: {} ({} stiffness rows)", rss(), model.stiffness.rows());
    }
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
        if r.done {
            println!("done it {} E {:.3}", r.iteration, r.energy.total);
            break;
        }
    }
    let _ = Phase::Done;
}
