//! The sweep with long continuation steps and samples from the branch's cubic against the
//! sweep that solves every sample (`max_step` = the sampling step, the sweep of before), in
//! one sitting, the two alternated: wall time (median of the runs), Hessians, how the samples
//! were found, and the largest difference of any sample's y0 (over R), stage torques, stage
//! forces and total energy (each over its largest value on the path) and lowest eigenvalue
//! (relative), with the snaps' kinds (asserted equal) and phi*. On the default, wide and
//! elastomer ribbons at N = 50 and 100, along the paper's protocol.
//!
//! `cargo run --release --example sweep_samples -- [RUNS] [MAX_STEP_DEG] [TO_DEG]`
//! (default 5, 4 and 180).

use ribbon_actuator::Real;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::sweep::{Sample, SweepOptions, SweepResult, sweep};

#[path = "common/work.rs"]
#[allow(dead_code)]
mod work;

fn run(cfg: &SimConfig, options: SweepOptions) -> (SweepResult, f64, usize) {
    let mut s = work::solver(cfg);
    let t = std::time::Instant::now();
    let res = sweep(&mut s, options, |_| {}).expect("the sweep succeeds");
    (res, t.elapsed().as_secs_f64() * 1e3, s.stats.hessians)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The largest difference of `f` between the two sweeps' samples, over its largest value.
fn worst(a: &SweepResult, b: &SweepResult, f: impl Fn(&Sample) -> Vec<Real>) -> Real {
    let scale = b.samples.iter().flat_map(&f).fold(0.0, |m: Real, x| m.max(x.abs()));
    let d = a
        .samples
        .iter()
        .zip(&b.samples)
        .flat_map(|(x, y)| {
            f(x).into_iter()
                .zip(f(y))
                .map(|(p, q)| (p - q).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, Real::max);
    d / scale
}

fn main() {
    let arg = |i: usize, default: f64| std::env::args().nth(i).and_then(|a| a.parse().ok()).unwrap_or(default);
    let runs = arg(1, 5.0) as usize;
    let long = arg(2, 4.0);
    let to = arg(3, 180.0);
    println!(
        "| config | N | solved ms | cubic ms | ratio | Hessians (solved, cubic) | samples (cubic, solved, redone) | y0 / R | torque | force | energy | lowest eigenvalue | phi* diff (deg) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for name in ["default.yaml", "wide.yaml", "elastomer.yaml"] {
        for n in [50, 100] {
            let mut cfg = work::config_file(name);
            cfg.segments = n;
            let interpolated = SweepOptions {
                to: to.to_radians(),
                max_step: long.to_radians(),
                ..SweepOptions::default()
            };
            let solved = SweepOptions {
                max_step: interpolated.step,
                ..interpolated
            };
            let (mut ts, mut ti) = (Vec::new(), Vec::new());
            let (mut b, mut a) = (None, None);
            for _ in 0..runs {
                let r = run(&cfg, solved);
                ts.push(r.1);
                b = Some(r);
                let r = run(&cfg, interpolated);
                ti.push(r.1);
                a = Some(r);
            }
            let ((a, _, ha), (b, _, hb)) = (a.unwrap(), b.unwrap());
            assert_eq!(a.samples.len(), b.samples.len());
            let kinds = |r: &SweepResult| r.snaps.iter().map(|s| s.kind.name()).collect::<Vec<_>>();
            assert_eq!(kinds(&a), kinds(&b), "{name} N = {n}");
            let r = cfg.ribbon.arch_radius;
            let dy = a
                .samples
                .iter()
                .zip(&b.samples)
                .map(|(x, y)| (x.obs.y0 - y.obs.y0).abs() / r)
                .fold(0.0, Real::max);
            let dt = worst(&a, &b, |s| s.obs.stage_torque.to_vec());
            let df = worst(&a, &b, |s| s.obs.wrench.iter().flat_map(|w| w.force).collect());
            let de = worst(&a, &b, |s| vec![s.obs.energy.total()]);
            let dl = a
                .samples
                .iter()
                .zip(&b.samples)
                .map(|(x, y)| (x.lowest_eigenvalue / y.lowest_eigenvalue - 1.0).abs())
                .fold(0.0, Real::max);
            let dphi = match (a.phi_star, b.phi_star) {
                (Some(x), Some(y)) => format!("{:.1e}", (x - y).to_degrees().abs()),
                _ => "none".to_string(),
            };
            let (ms_s, ms_i) = (median(ts), median(ti));
            println!(
                "| {name} | {n} | {ms_s:.1} | {ms_i:.1} | {:.2} | {hb}, {ha} | {}, {}, {} | {dy:.1e} | {dt:.1e} | {df:.1e} | {de:.1e} | {dl:.1e} | {dphi} |",
                ms_i / ms_s,
                a.work.interpolated,
                a.work.stepped,
                a.work.redone,
            );
        }
    }
}
