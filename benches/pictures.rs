//! Speed of the pictures (`ribbon_actuator::picture`): a 12-panel picture at N = 100 (six
//! stage angles of the paper's sweep, 0 to 180 deg, each from the front and from above), the
//! strips from the states included; the target is under 0.5 s. The stroboscopic
//! overlay of the same six, and a 32-frame animation, beside it.
//!
//! `cargo bench --bench pictures`; results with the machine in docs/BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::picture::{self, Frame, Layout, View};
use ribbon_actuator::rod::{RodModel, RodState};
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep_with_states};
use std::hint::black_box;

/// The states of the default ribbon at N = `n` along the sweep, every `every` samples.
fn states(n: usize, every: usize) -> (SimConfig, Vec<(f64, RodState)>) {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    let model = RodModel::new(&cfg).unwrap();
    let mut solver = Solver::new(model, cfg.solver);
    let mut all = Vec::new();
    sweep_with_states(&mut solver, SweepOptions::default(), |s, state| {
        all.push((s.phi.to_degrees(), state.clone()))
    })
    .unwrap();
    let picked = all.into_iter().step_by(every).collect();
    (cfg, picked)
}

fn frames(solver: &mut Solver, states: &[(f64, RodState)]) -> Vec<Frame> {
    states
        .iter()
        .map(|(deg, state)| Frame {
            label: format!("phi = {deg:.1} deg"),
            strip: solver.strip(&mut state.clone()),
        })
        .collect()
}

fn pictures(c: &mut Criterion) {
    let mut g = c.benchmark_group("picture_n100");
    // 0, 36, 72, 108, 144, 180 deg (samples every 0.5 deg).
    let (cfg, six) = states(100, 72);
    assert_eq!(six.len(), 6);
    let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let views = [View::Front, View::Top];
    g.bench_function("12_panels", |b| {
        b.iter(|| {
            let f = frames(&mut solver, &six);
            black_box(picture::picture(&f, &views, Layout::Panels, "bench").len())
        })
    });
    g.bench_function("overlay_6_frames_2_views", |b| {
        b.iter(|| {
            let f = frames(&mut solver, &six);
            black_box(picture::picture(&f, &views, Layout::Overlay, "bench").len())
        })
    });
    // 32 frames: every 11.5 deg or so of the sweep.
    let (_, many) = states(100, 11);
    let many: Vec<_> = many.into_iter().take(32).collect();
    g.bench_function("animation_32_frames", |b| {
        b.iter(|| {
            let f = frames(&mut solver, &many);
            black_box(picture::animation(&f, &views, 4.0, "bench").len())
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = pictures
}
criterion_main!(benches);
