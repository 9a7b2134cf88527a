//! Shared helpers of the integration tests.
#![allow(dead_code)]

use ribbon_actuator::params::{RibbonStretchForm, SimConfig};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, SweepResult, sweep};

/// The default (narrow steel) configuration without the in-plane stretching term.
pub fn kirchhoff(f: impl FnOnce(&mut SimConfig)) -> SimConfig {
    let mut cfg = SimConfig::default_config();
    cfg.ribbon_stretch = RibbonStretchForm::Off;
    f(&mut cfg);
    cfg
}

/// A solver for a configuration.
pub fn solver(cfg: &SimConfig) -> Solver {
    Solver::new(RodModel::new(cfg).expect("valid configuration"), cfg.solver)
}

/// The paper's protocol from 0 to `to_deg`.
pub fn run_sweep(cfg: &SimConfig, to_deg: f64) -> SweepResult {
    let mut s = solver(cfg);
    let opts = SweepOptions {
        to: to_deg.to_radians(),
        ..SweepOptions::default()
    };
    sweep(&mut s, opts, |_| {}).expect("sweep succeeds")
}
