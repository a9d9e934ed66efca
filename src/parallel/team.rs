//! A parallel-for whose idle helper threads spin before they park (native, and the threaded browser build).
//!
//! Why not rayon here: the solver's L-BFGS iteration is a few dozen short parallel regions separated by short
//! serial stretches. Rayon's idle workers park almost at once, and waking a parked thread is slow on virtual CPUs
//! (a halt state), so most regions would run on the calling thread alone. Here helpers poll for the next region
//! for [`SPIN`] before parking (the OpenMP "active wait" policy), so a region starts on every thread at once
//! (`cargo run --release --example parallel_bench` compares the overheads with rayon's). The caller takes indices
//! from the front and helpers from the back, so each thread works through a contiguous run of the data as under
//! rayon's halving. Rayon stays for everything else (sorting, the
//! tetrahedralizer). The low-latency pools on crates.io that spin before parking
//! (`micropool`) need a newer Rust than this project's; the need here is one primitive, [`run`].
//!
//! One region runs at a time: a call while another thread's region is open, or from inside a region, goes to
//! rayon or runs inline. Natively the helpers are `rayon::current_num_threads() − 1` threads started on first use, so
//! `RAYON_NUM_THREADS` sets both. In the threaded browser build (no `std::thread` there) they are
//! [`set_browser_threads`]` − 1` long-running jobs on rayon's pool of Web Workers, which the page makes that many
//! workers larger than rayon itself needs; they count their polls instead of reading a clock (`Instant` has none
//! there), and a parked helper waits on the shared memory (`Atomics.wait`, allowed in workers; the caller is the page's
//! solver worker, never the page's own thread, which may not block).
//!
//! Protocol (all atomics `SeqCst`): `state` packs a generation (bits 16–63; odd while a region is open) and the
//! number of helpers inside the region (bits 0–15). A helper joins only by a compare-exchange that increments the
//! count of an open generation, and only then reads the region pointer; the caller closes the generation (so no
//! helper can join any more) after every index is done and returns only when the count is back to zero. So the
//! region, which lives on the caller's stack, is never touched after `run` returns.

use std::any::Any;
use std::cell::Cell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering::SeqCst};
use std::sync::{Condvar, Mutex, OnceLock};
#[cfg(not(target_arch = "wasm32"))]
use std::time::{Duration, Instant};

/// How long an idle helper polls for the next region before it parks.
#[cfg(not(target_arch = "wasm32"))]
const SPIN: Duration = Duration::from_millis(2);

/// Without a clock (wasm32), polls before an idle helper parks: some 2 ms of atomic loads, as natively.
#[cfg(target_arch = "wasm32")]
const SPIN_POLLS: u32 = 1 << 20;

/// An idle helper's polling: whether it has polled long enough to park.
struct Idle {
    #[cfg(not(target_arch = "wasm32"))]
    since: Instant,
    polls: u32,
}

impl Idle {
    fn new() -> Idle {
        Idle {
            #[cfg(not(target_arch = "wasm32"))]
            since: Instant::now(),
            polls: 0,
        }
    }

    /// Counts one poll; true once the helper should park.
    fn too_long(&mut self) -> bool {
        self.polls = self.polls.wrapping_add(1);
        #[cfg(not(target_arch = "wasm32"))]
        {
            self.polls.is_multiple_of(256) && self.since.elapsed() > SPIN
        }
        #[cfg(target_arch = "wasm32")]
        {
            self.polls >= SPIN_POLLS
        }
    }
}

/// The browser's threads for the team, the caller's included (0 until [`set_browser_threads`]).
#[cfg(target_arch = "wasm32")]
static BROWSER_THREADS: AtomicUsize = AtomicUsize::new(0);

/// Sets the team's size in the threaded browser build (before its first region; later calls change nothing). Rayon's
/// pool must have at least `threads − 1` more workers than rayon's own regions need: the helpers keep theirs.
#[cfg(target_arch = "wasm32")]
pub fn set_browser_threads(threads: usize) {
    BROWSER_THREADS.store(threads, SeqCst);
}

/// Helper threads to start: one fewer than the threads the team should use.
fn helper_count() -> usize {
    #[cfg(not(target_arch = "wasm32"))]
    let threads = rayon::current_num_threads();
    #[cfg(target_arch = "wasm32")]
    let threads = BROWSER_THREADS.load(SeqCst).min(rayon::current_num_threads());
    threads.saturating_sub(1).min(MEMBERS as usize)
}

/// Whether the team may start: always natively; in the browser once [`set_browser_threads`] said how large it is (before
/// that, rayon's pool may not exist yet, and asking it would make a pool of one thread for good).
fn ready() -> bool {
    #[cfg(target_arch = "wasm32")]
    {
        BROWSER_THREADS.load(SeqCst) > 1
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        true
    }
}

/// The threads a region runs on (the caller's and the helpers').
pub fn threads() -> usize {
    if ready() {
        team().helpers + 1
    } else {
        1
    }
}

/// Starts helper `k`, or says it could not.
#[cfg(not(target_arch = "wasm32"))]
fn spawn_helper(k: usize, team: &'static Team) -> bool {
    std::thread::Builder::new().name(format!("crossframe-{k}")).spawn(move || helper(team)).is_ok()
}

#[cfg(target_arch = "wasm32")]
fn spawn_helper(_k: usize, team: &'static Team) -> bool {
    rayon::spawn(move || helper(team));
    true
}

/// The low bits of `Team::state` count the helpers inside the open region.
const MEMBERS: u64 = 0xffff;
/// One generation in `Team::state`.
const GENERATION: u64 = 1 << 16;

/// One parallel-for, on the caller's stack for the duration of [`run`].
struct Region {
    /// The caller's closure; `'static` only in name (see the module docs for why it cannot outlive the call).
    job: &'static (dyn Fn(usize) + Sync),
    /// The indices not handed out yet, `front..back` (`front << 32 | back`): the caller takes them from the front,
    /// helpers from the back, so each thread works through a contiguous run of the data (as rayon's halving does).
    unclaimed: AtomicU64,
    /// Indices finished.
    done: AtomicUsize,
    /// The first panic of a job, resumed on the caller's thread.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

impl Region {
    /// The next unclaimed index, from the front or the back.
    fn claim(&self, from_front: bool) -> Option<usize> {
        let mut v = self.unclaimed.load(SeqCst);
        loop {
            let (front, back) = (v >> 32, v & 0xffff_ffff);
            if front >= back {
                return None;
            }
            let (next, i) = if from_front { (v + (1 << 32), front) } else { (v - 1, back - 1) };
            match self.unclaimed.compare_exchange_weak(v, next, SeqCst, SeqCst) {
                Ok(_) => return Some(i as usize),
                Err(now) => v = now,
            }
        }
    }

    /// Runs indices until none are left.
    fn work(&self, from_front: bool) {
        while let Some(i) = self.claim(from_front) {
            if let Err(payload) = catch_unwind(AssertUnwindSafe(|| (self.job)(i))) {
                self.panic.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(payload);
            }
            self.done.fetch_add(1, SeqCst);
        }
    }
}

struct Team {
    state: AtomicU64,
    region: AtomicPtr<Region>,
    /// Helpers parked (or about to) on `wake`.
    sleepers: AtomicUsize,
    park: Mutex<()>,
    wake: Condvar,
    /// Held by the thread whose region is open.
    owner: Mutex<()>,
    helpers: usize,
    /// Helpers that have started their loop.
    joined: AtomicUsize,
}

thread_local! {
    /// Set on helper threads, and on a caller while its region runs: nested regions run inline.
    static INSIDE: Cell<bool> = const { Cell::new(false) };
}

fn team() -> &'static Team {
    static TEAM: OnceLock<Team> = OnceLock::new();
    let team = TEAM.get_or_init(|| Team {
        state: AtomicU64::new(0),
        region: AtomicPtr::new(std::ptr::null_mut()),
        sleepers: AtomicUsize::new(0),
        park: Mutex::new(()),
        wake: Condvar::new(),
        owner: Mutex::new(()),
        helpers: helper_count(),
        joined: AtomicUsize::new(0),
    });
    static STARTED: OnceLock<usize> = OnceLock::new();
    STARTED.get_or_init(|| {
        let started = (0..team.helpers).filter(|&k| spawn_helper(k, team)).count();
        // In the browser the helpers are jobs in rayon's queue: wait until each is on a worker of its own, so that no
        // rayon worker waiting inside a `join` later steals one and never comes back from it.
        #[cfg(target_arch = "wasm32")]
        while team.joined.load(SeqCst) < started {
            std::hint::spin_loop();
        }
        started
    });
    team
}

/// A helper thread: joins every region it sees open, parks after [`SPIN`] without one.
fn helper(team: &'static Team) {
    INSIDE.with(|c| c.set(true));
    team.joined.fetch_add(1, SeqCst);
    let mut last = 0u64;
    loop {
        let mut idle = Idle::new();
        loop {
            let s = team.state.load(SeqCst);
            let generation = s >> 16;
            if generation & 1 == 1 && generation != last {
                if team.state.compare_exchange(s, s + 1, SeqCst, SeqCst).is_ok() {
                    last = generation;
                    break;
                }
                continue;
            }
            std::hint::spin_loop();
            if idle.too_long() {
                let mut guard = team.park.lock().unwrap_or_else(|e| e.into_inner());
                team.sleepers.fetch_add(1, SeqCst);
                loop {
                    let g = team.state.load(SeqCst) >> 16;
                    if g & 1 == 1 && g != last {
                        break;
                    }
                    guard = team.wake.wait(guard).unwrap_or_else(|e| e.into_inner());
                }
                team.sleepers.fetch_sub(1, SeqCst);
                drop(guard);
                idle = Idle::new();
            }
        }
        // Joined: the region stays alive until this helper leaves (the caller waits for the member count).
        let region = team.region.load(SeqCst);
        // SAFETY: `region` was stored before the generation opened and is cleared only after it closed with no
        // members; this helper is a member, so the caller is still inside `run` and the `Region` is alive.
        unsafe { (*region).work(false) };
        team.state.fetch_sub(1, SeqCst);
    }
}

/// Calls `f(i)` for every `i in 0..n`, each exactly once, spread over the team; returns when all are done. A panic in
/// `f` is resumed here (after every index ran) natively; the browser build aborts on a panic (its worker traps, and
/// the page replaces the solver's worker).
pub fn run(n: usize, f: &(dyn Fn(usize) + Sync)) {
    let inline = || (0..n).for_each(f);
    if n <= 1 || n > u32::MAX as usize || INSIDE.with(|c| c.get()) || !ready() {
        return inline();
    }
    let team = team();
    if team.helpers == 0 {
        return inline();
    }
    let Ok(_owner) = team.owner.try_lock() else {
        use rayon::prelude::*;
        return (0..n).into_par_iter().for_each(f);
    };
    // SAFETY: only the lifetime is erased. `Region` (holding this reference) is dropped at the end of this call, and
    // no helper touches it after: see the protocol in the module docs and the waits below.
    let job: &'static (dyn Fn(usize) + Sync) = unsafe { std::mem::transmute(f) };
    let region =
        Region { job, unclaimed: AtomicU64::new(n as u64), done: AtomicUsize::new(0), panic: Mutex::new(None) };
    team.region.store(&region as *const Region as *mut Region, SeqCst);
    let closed = team.state.load(SeqCst);
    debug_assert!(closed & MEMBERS == 0 && (closed >> 16) & 1 == 0);
    team.state.store(closed + GENERATION, SeqCst);
    if team.sleepers.load(SeqCst) > 0 {
        let _guard = team.park.lock().unwrap_or_else(|e| e.into_inner());
        team.wake.notify_all();
    }
    INSIDE.with(|c| c.set(true));
    region.work(true);
    INSIDE.with(|c| c.set(false));
    while region.done.load(SeqCst) < n {
        std::hint::spin_loop();
    }
    // Close the generation (helpers may be joining concurrently: retry), then wait for the members to leave.
    let mut s = team.state.load(SeqCst);
    while let Err(now) = team.state.compare_exchange(s, s + GENERATION, SeqCst, SeqCst) {
        s = now;
    }
    while team.state.load(SeqCst) & MEMBERS != 0 {
        std::hint::spin_loop();
    }
    team.region.store(std::ptr::null_mut(), SeqCst);
    let panic = region.panic.into_inner().unwrap_or_else(|e| e.into_inner());
    if let Some(payload) = panic {
        resume_unwind(payload);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_index_runs_once_and_panics_reach_the_caller() {
        let counts: Vec<AtomicUsize> = (0..1000).map(|_| AtomicUsize::new(0)).collect();
        for _ in 0..200 {
            run(counts.len(), &|i| {
                counts[i].fetch_add(1, SeqCst);
            });
        }
        assert!(counts.iter().all(|c| c.load(SeqCst) == 200));
        // Nested regions run inline.
        let total = AtomicUsize::new(0);
        run(8, &|_| run(8, &|_| _ = total.fetch_add(1, SeqCst)));
        assert_eq!(total.load(SeqCst), 64);
        let caught = catch_unwind(|| run(64, &|i| assert!(i != 37, "job {i} failed")));
        assert!(caught.is_err());
        // The team still works after a panic.
        let after = AtomicUsize::new(0);
        run(100, &|_| _ = after.fetch_add(1, SeqCst));
        assert_eq!(after.load(SeqCst), 100);
    }

    /// With helpers, a region's work is shared: over regions of eight 2-ms jobs (long enough for a parked helper to
    /// wake and join), some jobs run off the calling thread. A team that silently ran everything on the caller
    /// would still give right results, so this is what shows the helpers work.
    #[test]
    fn helpers_take_part_in_regions() {
        if team().helpers == 0 {
            return;
        }
        let caller = std::thread::current().id();
        let elsewhere = AtomicUsize::new(0);
        for _ in 0..5 {
            // Another test may hold the team (then rayon runs the region, also off this thread as a rule).
            run(8, &|_| {
                std::thread::sleep(Duration::from_millis(2));
                if std::thread::current().id() != caller {
                    elsewhere.fetch_add(1, SeqCst);
                }
            });
        }
        assert!(elsewhere.load(SeqCst) > 0, "every job ran on the calling thread");
    }
}
