//! The implicit steps allocate nothing once their buffers exist (issue "Dynamics at real
//! time": no allocation on the hot path; docs/BENCHMARKS.md, "Adaptive steps and a lean
//! Newton"): a counting allocator, per thread, around fixed and adaptive BDF2 steps of a
//! ringing ribbon, after a few steps that size the buffers; and around the node's loop (the
//! dynamics, the followed equilibrium's update, the observables) between snaps.

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::{BesideMode, Simulation};
use ribbon_actuator::dynamics::{DynState, Dynamics, Integrator, StagePath, StepControl};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // (try_with: the thread's slot may be gone while the thread exits.)
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

/// The ribbon of `benches/newton.rs`'s step: stages at rest at 86 deg, ringing in its
/// lowest mode at 1e-3 R.
fn ringing(n: usize) -> (SimConfig, Solver, DynState) {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let mut state = solver.model.base_state();
    state.set_stage(&solver.model, [1.5, 1.5]);
    solver.newton(&mut state).unwrap();
    let (_, mode) = solver.lowest_mode(&mut state);
    let mut d = DynState::at_rest(state, 0.0);
    solver.advance(&mut d.rod, &mode, 1e-3 / solver.size_of(&mode));
    (cfg, solver, d)
}

#[test]
fn implicit_steps_allocate_nothing_once_warm() {
    for n in [24, 50] {
        // Fixed steps of the former default 1e-4 s.
        let (cfg, mut solver, mut d) = ringing(n);
        let mut fixed = Dynamics::new(Integrator::Bdf2, cfg.damping);
        for _ in 0..5 {
            fixed.step(&mut solver, &mut d, [1.5, 1.5], 1e-4).unwrap();
        }
        let k = allocations_in(|| {
            for _ in 0..50 {
                fixed.step(&mut solver, &mut d, [1.5, 1.5], 1e-4).unwrap();
            }
        });
        assert_eq!(k, 0, "N = {n}: fixed BDF2 steps allocated {k} times");

        // Adaptive steps at the defaults, the stages turning at their speed limit (the
        // node's case): each advance a 1 ms control period along the stages' path.
        let (cfg, mut solver, mut d) = ringing(n);
        let control = StepControl {
            adaptive: true,
            tolerance: cfg.tolerance,
            max_dt: cfg.dt,
        };
        let mut adaptive = Dynamics::with_control(Integrator::Bdf2, cfg.damping, control);
        let rate = cfg.stage.max_speed;
        let period = |adaptive: &mut Dynamics, solver: &mut Solver, d: &mut DynState| {
            let (t0, from) = (d.time, d.rod.stage);
            let path = StagePath {
                t0,
                t1: t0 + 1e-3,
                from,
                to: [from[0] + rate * 1e-3, from[1] + rate * 1e-3],
            };
            while path.t1 - d.time > 1e-12 {
                adaptive.advance_adaptive(solver, d, &path, path.t1).unwrap();
            }
        };
        for _ in 0..5 {
            period(&mut adaptive, &mut solver, &mut d);
        }
        let k = allocations_in(|| {
            for _ in 0..20 {
                period(&mut adaptive, &mut solver, &mut d);
            }
        });
        assert_eq!(k, 0, "N = {n}: adaptive BDF2 steps allocated {k} times");
    }
}

#[test]
fn the_nodes_loop_allocates_nothing_between_snaps_but_the_trackers_copy_for_its_update_beside() {
    // The node's period (a command, `advance_and_catch_up_with` of 1 ms: the dynamics and the
    // catch-up of the followed equilibrium, the observables) with both stages turning at
    // their speed limit, so the dynamics run throughout and the equilibrium follows them
    // every period: from 0.1 to 0.4 s, 18 to 72 deg, well before the fold (a snap's onset,
    // its landing's descent and its event allocate, once a snap). In place, nothing; with
    // the update computed beside the period (the node's default), a copy of the tracker and
    // its hand-over to the other thread, once a period at most.
    for n in [24, 50] {
        let mut cfg = SimConfig::default_config();
        cfg.segments = n;
        for mode in [BesideMode::Off, BesideMode::Always] {
            let mut sim = Simulation::new(&cfg).unwrap();
            sim.follow_beside(mode);
            let rate = cfg.stage.max_speed;
            let mut k = 0;
            let mut period = |sim: &mut Simulation| {
                k += 1;
                let phi = rate * 1e-3 * k as f64;
                sim.command([phi, phi]).unwrap();
                sim.advance_and_catch_up_with(1e-3, &mut |_, _| false).unwrap();
                let _ = sim.observe();
            };
            for _ in 0..100 {
                period(&mut sim);
            }
            let copy = allocations_in(|| drop(sim.tracker().clone()));
            let served = sim.counters.tracking_beside;
            let count = allocations_in(|| {
                for _ in 0..300 {
                    period(&mut sim);
                }
            });
            let served = sim.counters.tracking_beside - served;
            assert!(sim.events.is_empty() && sim.snap_in_progress().is_none());
            assert!(sim.counters.dynamic_steps > 300, "{:?}", sim.counters);
            // The hand-over: the job, the flag shared with it, the channel of its result.
            const HAND_OVER: usize = 8;
            let bound = match mode {
                BesideMode::Off => 0,
                _ => {
                    assert!(served >= 290, "N = {n}: {served} of 300 updates beside");
                    300 * (copy + HAND_OVER)
                }
            };
            assert!(
                count <= bound,
                "N = {n}, {mode:?}: 300 periods of the node's loop allocated {count} times (a tracker's copy {copy})"
            );
        }
    }
}
