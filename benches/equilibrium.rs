//! Speed of the static core: one Newton iteration (assembly, factorization, solve) against
//! N, one equilibrium solve, and the whole 0 -> 180 deg sweep with phi* located.
//!
//! `cargo bench --bench equilibrium`; results with the machine in docs/BENCHMARKS.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ribbon_actuator::config::{RibbonStretchForm, SimConfig};
use ribbon_actuator::linalg::{BandLdlt, BandMatrix};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::rod::energy::{Evaluation, Level, evaluate};
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};
use std::hint::black_box;

fn config(n: usize) -> SimConfig {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    cfg.ribbon_stretch = RibbonStretchForm::Off;
    cfg
}

fn newton_iteration(c: &mut Criterion) {
    let mut g = c.benchmark_group("newton_iteration");
    for n in [50, 100, 200, 400] {
        let cfg = config(n);
        let model = RodModel::new(&cfg).unwrap();
        let mut state = model.base_state();
        state.set_stage(&model, [0.5, 0.5]);
        let mut eval = Evaluation::new(&model);
        let free = model.free_range();
        let mut block = BandMatrix::zeros(0, 0);
        let mut ldlt = BandLdlt::new();
        let mut rhs = vec![0.0; free.len()];
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                evaluate(&model, &state, &state.q, Level::Hessian, &mut eval);
                eval.hess.principal_block_into(free.start, free.end, &mut block);
                ldlt.factor(&block);
                rhs.copy_from_slice(&eval.grad[free.clone()]);
                ldlt.solve_in_place(&mut rhs);
                black_box(rhs[0])
            })
        });
    }
    g.finish();
}

fn equilibrium_solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("equilibrium_solve");
    for n in [50, 100] {
        let cfg = config(n);
        let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        // From the arch at rest to the equilibrium at phi = 30 deg: a cold solve.
        let mut start = solver.model.base_state();
        start.set_stage(&solver.model, [30f64.to_radians(); 2]);
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let mut s = start.clone();
                solver.newton(&mut s).unwrap();
                black_box(s.q[10])
            })
        });
    }
    g.finish();
}

fn full_sweep(c: &mut Criterion) {
    let mut g = c.benchmark_group("sweep_0_to_180_step_0.5deg");
    g.sample_size(10);
    for n in [50, 100] {
        let cfg = config(n);
        let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let res = sweep(&mut solver, SweepOptions::default(), |_| {}).unwrap();
                black_box(res.phi_star)
            })
        });
    }
    g.finish();
}

/// A solver of the default ribbon at `n` segments and its equilibrium at 60 deg (both
/// stages), followed there from the arch at rest.
fn at_60_deg(n: usize) -> (Solver, ribbon_actuator::rod::RodState) {
    let cfg = config(n);
    let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let mut state = solver.model.base_state();
    solver.newton(&mut state).unwrap();
    ribbon_actuator::solver::continuation::Continuation::new(&mut solver, &mut state, Default::default())
        .advance(&mut state, [1.0, 1.0], 60f64.to_radians())
        .unwrap();
    (solver, state)
}

/// The hybrid simulation's quasi-static update: the equilibrium re-solved after a stage
/// move of 0.1 deg (both stages), from a tracked state at 60 deg.
fn quasi_static_update(c: &mut Criterion) {
    let mut g = c.benchmark_group("quasi_static_update_0.1deg");
    for n in [50, 100] {
        let (mut solver, mut state) = at_60_deg(n);
        let step = 0.1f64.to_radians();
        let mut sign = 1.0;
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                // Back and forth, so the state stays near 60 deg.
                state = solver.track(&mut state, [sign, sign], step, None).unwrap();
                sign = -sign;
                black_box(state.q[10])
            })
        });
    }
    g.finish();
}

/// The hybrid's quasi-static update: the followed equilibrium (`Tracker::follow`) brought
/// on by 0.1 deg (both stages), from 60 deg onward, with the branch's memory in place (the
/// cubic predictor through the previous two points, the lowest mode for the fold's test), as
/// `Simulation` makes it. Onward, not back and forth: a reversal forgets the previous
/// points. Started again at 60 deg whenever it passes 100 deg, well before the fold: about
/// four updates' work once in 400 updates, a 1 % bias.
fn tracker_follow(c: &mut Criterion) {
    use ribbon_actuator::solver::continuation::Tracker;
    let mut g = c.benchmark_group("tracker_follow_0.1deg");
    for n in [50, 100] {
        let (solver, start) = at_60_deg(n);
        let step = 0.1f64.to_radians();
        let fresh = |solver: &Solver| {
            let mut t = Tracker::new(solver.clone(), start.clone(), Default::default());
            // Two updates, so that the branch remembers two previous points.
            for k in 1..=2 {
                let phi = start.stage[0] + k as f64 * step;
                t.follow([phi, phi]).unwrap();
            }
            t
        };
        let mut tracker = fresh(&solver);
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                if tracker.state.stage[0] > 100f64.to_radians() {
                    tracker = fresh(&solver);
                }
                let phi = tracker.state.stage[0] + step;
                tracker.follow([phi, phi]).unwrap();
                black_box(tracker.state.q[10])
            })
        });
    }
    g.finish();
}

/// One dynamic step (BDF2, dt = t_b/20) during free ringing at N = 50, and the explicit
/// step at 0.9 of its limit.
fn dynamic_step(c: &mut Criterion) {
    use ribbon_actuator::dynamics::{DynState, Dynamics, Integrator};
    let mut g = c.benchmark_group("dynamic_step_n50");
    let cfg = config(50);
    let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let mut state = solver.model.base_state();
    state.set_stage(&solver.model, [0.5, 0.5]);
    solver.newton(&mut state).unwrap();
    let (_, mode) = solver.lowest_mode(&mut state);
    let t_b = cfg.ribbon.bending_time();
    let limit = solver.model.rest_length / cfg.ribbon.sound_speed();
    for (name, integrator, dt) in [
        ("bdf2_tb_over_20", Integrator::Bdf2, t_b / 20.0),
        ("implicit_euler_tb_over_20", Integrator::ImplicitEuler, t_b / 20.0),
        ("symplectic_0.9_limit", Integrator::Symplectic, 0.9 * limit),
    ] {
        let mut d = DynState::at_rest(state.clone(), 0.0);
        solver.advance(&mut d.rod, &mode, 1e-3 / solver.size_of(&mode));
        let mut dy = Dynamics::new(integrator, cfg.damping);
        g.bench_function(name, |b| {
            b.iter(|| {
                dy.step(&mut solver, &mut d, [0.5, 0.5], dt).unwrap();
                black_box(d.v[10])
            })
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    newton_iteration,
    equilibrium_solve,
    full_sweep,
    quasi_static_update,
    tracker_follow,
    dynamic_step
);
criterion_main!(benches);
