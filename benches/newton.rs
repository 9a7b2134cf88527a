//! The parts of a Newton iteration and of an implicit time step, each on its own: the
//! energy, gradient and Hessian evaluations, the banded factorization and solve, and one
//! BDF2 step of a ringing ribbon, at N = 50 and 100.
//!
//! `cargo bench --bench newton`; results with the machine in docs/BENCHMARKS.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::{DynState, Dynamics, Integrator};
use ribbon_actuator::linalg::{BandLdlt, BandMatrix};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::rod::energy::{Evaluation, Level, evaluate};
use ribbon_actuator::solver::Solver;
use std::hint::black_box;

fn config(n: usize) -> SimConfig {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    cfg
}

fn components(c: &mut Criterion) {
    let mut g = c.benchmark_group("newton_parts");
    for n in [50, 100] {
        let cfg = config(n);
        let model = RodModel::new(&cfg).unwrap();
        let mut state = model.base_state();
        state.set_stage(&model, [1.5, 1.5]);
        let mut eval = Evaluation::new(&model);
        let free = model.free_range();
        for (name, level) in [
            ("energy", Level::Energy),
            ("gradient", Level::Gradient),
            ("hessian", Level::Hessian),
        ] {
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    evaluate(&model, &state, &state.q, level, &mut eval);
                    black_box(eval.energy.total())
                })
            });
        }
        evaluate(&model, &state, &state.q, Level::Hessian, &mut eval);
        let mut block = BandMatrix::zeros(0, 0);
        eval.hess.principal_block_into(free.start, free.end, &mut block);
        let mut ldlt = BandLdlt::new();
        g.bench_with_input(BenchmarkId::new("factor", n), &n, |b, _| {
            b.iter(|| {
                ldlt.factor(&block);
                black_box(ldlt.negative_pivots())
            })
        });
        // Factorized here too: with a filter that skips the factor bench, the solves would
        // otherwise run on the empty factorization.
        ldlt.factor(&block);
        let mut rhs = vec![0.0; free.len()];
        g.bench_with_input(BenchmarkId::new("solve", n), &n, |b, _| {
            b.iter(|| {
                rhs.copy_from_slice(&eval.grad[free.clone()]);
                ldlt.solve_in_place(&mut rhs);
                black_box(rhs[0])
            })
        });
        let mut rhs2 = vec![0.0; free.len()];
        g.bench_with_input(BenchmarkId::new("solve_pair", n), &n, |b, _| {
            b.iter(|| {
                rhs.copy_from_slice(&eval.grad[free.clone()]);
                rhs2.copy_from_slice(&eval.grad[free.clone()]);
                ldlt.solve_pair_in_place(&mut rhs, &mut rhs2);
                black_box(rhs[0] + rhs2[0])
            })
        });
    }
    g.finish();
}

/// One BDF2 step of a ringing ribbon (amplitude 1e-3 R in its lowest mode) at the default
/// `dynamics.dt = 1e-4` s, its stages at rest at 86 deg.
fn bdf2_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("bdf2_step_ringing");
    for n in [50, 100] {
        let cfg = config(n);
        let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        let mut state = solver.model.base_state();
        state.set_stage(&solver.model, [1.5, 1.5]);
        solver.newton(&mut state).unwrap();
        let (_, mode) = solver.lowest_mode(&mut state);
        let mut d = DynState::at_rest(state.clone(), 0.0);
        solver.advance(&mut d.rod, &mode, 1e-3 / solver.size_of(&mode));
        let mut dy = Dynamics::new(Integrator::Bdf2, cfg.damping);
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                dy.step(&mut solver, &mut d, [1.5, 1.5], cfg.dt).unwrap();
                black_box(d.v[10])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, components, bdf2_step);
criterion_main!(benches);
