//! Speed of the static core: one Newton iteration (assembly, factorization, solve) against
//! N, one equilibrium solve, and the whole 0 -> 180 deg sweep with phi* located.
//!
//! `cargo bench --bench equilibrium`; results with the machine in docs/BENCHMARKS.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ribbon_actuator::linalg::{BandLdlt, BandMatrix};
use ribbon_actuator::params::{RibbonStretchForm, SimConfig};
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

criterion_group!(benches, newton_iteration, equilibrium_solve, full_sweep);
criterion_main!(benches);
