//! The price of trustworthy snap events: one update of the followed equilibrium (a
//! continuation step over one control period of stage motion at the 180 deg/s limit)
//! against the dynamic steps it accompanies, at N = 50 and 100; and the snap map of the
//! default ribbon (72 rays per branch, a full turn, on 2 threads).
//!
//! `cargo bench --bench tracking`; results with the machine in docs/BENCHMARKS.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::{DynState, Dynamics, Integrator};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::continuation::{ContinuationOptions, Tracker};
use std::hint::black_box;

/// The stage travel of one 1 ms control period at 180 deg/s (rad).
const PERIOD_TRAVEL: f64 = std::f64::consts::PI * 1e-3;

fn setup(n: usize) -> (SimConfig, Solver, ribbon_actuator::rod::RodState) {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let mut state = solver.model.base_state();
    state.set_stage(&solver.model, [1.5, 1.5]);
    solver.newton(&mut state).unwrap();
    (cfg, solver, state)
}

fn tracking(c: &mut Criterion) {
    let mut g = c.benchmark_group("tracking");
    for n in [50, 100] {
        let (cfg, mut solver, state) = setup(n);
        // A dynamic step (BDF2 at the default dt = 1e-4 s) of a ringing ribbon whose stages
        // move at the limit: a tenth of a control period.
        let mut d = DynState::at_rest(state.clone(), 0.0);
        let (_, mode) = solver.lowest_mode(&mut d.rod.clone());
        solver.advance(&mut d.rod, &mode, 1e-3 / solver.size_of(&mode));
        let mut dy = Dynamics::new(Integrator::Bdf2, cfg.damping);
        let mut phi = 1.5;
        let mut sign = 1.0;
        g.bench_with_input(BenchmarkId::new("bdf2_step", n), &n, |b, _| {
            b.iter(|| {
                phi += sign * PERIOD_TRAVEL / 10.0;
                if (phi - 1.5).abs() > 0.05 {
                    sign = -sign;
                }
                dy.step(&mut solver, &mut d, [phi, phi], cfg.dt).unwrap();
                black_box(d.v[10])
            })
        });
        // The tracker brought along one control period of that motion.
        let options = ContinuationOptions {
            max_step: 0.5f64.to_radians(),
            locate_tol: 0.01f64.to_radians(),
        };
        let mut tracker = Tracker::new(solver.clone(), state.clone(), options);
        let mut phi = 1.5;
        let mut sign = 1.0;
        g.bench_with_input(BenchmarkId::new("tracker_update", n), &n, |b, _| {
            b.iter(|| {
                phi += sign * PERIOD_TRAVEL;
                if (phi - 1.5).abs() > 0.05 {
                    sign = -sign;
                }
                let jumps = tracker.follow([phi, phi]).unwrap();
                black_box(jumps.len())
            })
        });
    }
    g.finish();
}

fn snap_map(c: &mut Criterion) {
    let mut g = c.benchmark_group("snap_map");
    g.sample_size(10);
    let (_, solver, _) = setup(50);
    g.bench_function("default_n50_72_rays_2_threads", |b| {
        b.iter(|| {
            let map = ribbon_actuator::solver::map::fold_map(&solver, 72, 2.0 * std::f64::consts::PI, 2).unwrap();
            black_box(map.base.len())
        })
    });
    g.finish();
}

criterion_group!(benches, tracking, snap_map);
criterion_main!(benches);
