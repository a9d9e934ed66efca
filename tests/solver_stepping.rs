//! `Solver::step(budget)` returns within its budget plus one unit of work (the contract the page's worker and the
//! CLI rely on), checked with a clock that advances a fixed tick per reading. Native and headless Chromium.

use crossframe::field::optimize::{Clock, Phase, Solver, SolverParams};
use crossframe::generate::builtin_model;
use std::sync::{Arc, Mutex};
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// Every reading advances time by `tick` seconds: one reading per unit of work, so time counts units.
struct TickClock {
    now: Arc<Mutex<f64>>,
    tick: f64,
}

impl Clock for TickClock {
    fn now_seconds(&self) -> f64 {
        let mut now = self.now.lock().unwrap_or_else(|e| e.into_inner());
        *now += self.tick;
        *now
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_step_stops_at_the_first_unit_past_its_budget() {
    let (mesh, _) = builtin_model("ball").expect("built in").build().expect("mesh");
    let mut solver = Solver::new(mesh, SolverParams::default()).expect("solver");
    let tick = 1e-3;
    solver.set_clock(Box::new(TickClock { now: Arc::new(Mutex::new(0.0)), tick }));
    let budget = 3.5e-3;
    let mut lbfgs_steps = 0;
    while !solver.is_done() {
        let before = solver.report(0.0);
        let r = solver.step(budget);
        // The reported time spans the units done plus the final reading: within the budget plus one unit.
        assert!(r.elapsed <= budget + 2.0 * tick + 1e-12, "a step took {} s for a budget of {budget} s", r.elapsed);
        if before.phase == Phase::Optimization && r.phase == Phase::Optimization {
            // About budget/tick units: four L-BFGS iterations (one reading each), never more.
            assert!(r.iteration - before.iteration <= 4, "{} iterations in one step", r.iteration - before.iteration);
            lbfgs_steps += 1;
        }
    }
    assert!(lbfgs_steps > 0);
    // A zero budget is exactly one unit.
    let (mesh, _) = builtin_model("ball").expect("built in").build().expect("mesh");
    let mut solver = Solver::new(mesh, SolverParams::default()).expect("solver");
    solver.set_clock(Box::new(TickClock { now: Arc::new(Mutex::new(0.0)), tick }));
    while solver.phase() != Phase::Optimization {
        solver.step(0.0);
    }
    let before = solver.report(0.0).iteration;
    let after = solver.step(0.0).iteration;
    assert_eq!(after, before + 1);
}

/// Natively the solver can move between threads, and where it steps does not change a bit of the field: stepped
/// from a plain thread (each step then hands its work to rayon's pool) and run to completion on this one.
#[cfg(not(target_arch = "wasm32"))]
#[test]
fn the_solver_is_send_and_steps_alike_on_any_thread() {
    fn assert_send<T: Send>(_: &T) {}
    let (mesh, _) = builtin_model("ball").expect("built in").build().expect("mesh");
    let mut here = Solver::new(mesh.clone(), SolverParams::default()).expect("solver");
    assert_send(&here);
    here.run_to_completion();
    let there = std::thread::spawn(move || {
        let mut s = Solver::new(mesh, SolverParams::default()).expect("solver");
        while !s.is_done() {
            s.step(0.01);
        }
        s
    })
    .join()
    .expect("thread");
    assert!(here.is_done() && there.is_done());
    assert_eq!(here.frames(), there.frames());
    assert_eq!(here.report(0.0).iteration, there.report(0.0).iteration);
}
