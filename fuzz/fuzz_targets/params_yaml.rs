//! Coverage-guided fuzzing of the parameter layer: any bytes as a ROS 2 parameter file, and
//! each line of them as a `--set KEY=VALUE`; whatever is accepted must build a configuration
//! or be refused with a reason, and an accepted configuration must hold only finite numbers.
//!
//! `cargo +nightly fuzz run params_yaml` (from the repository root; `tests/fuzz-campaign`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::params::ParamMap;

fn check(p: &ParamMap) {
    if let Ok(cfg) = SimConfig::from_params(p) {
        let r = cfg.ribbon;
        for x in [
            r.width,
            r.thickness,
            r.arch_radius,
            r.young_modulus,
            r.density,
            cfg.dt,
            cfg.tolerance,
        ] {
            assert!(x.is_finite(), "{cfg:?}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut p = ParamMap::defaults();
    if p.load_str(&text, "fuzz.yaml").is_ok() {
        check(&p);
    }
    let mut p = ParamMap::defaults();
    for line in text.lines().take(16) {
        if p.set_from_str(line, "--set").is_ok() {
            check(&p);
        }
    }
});
