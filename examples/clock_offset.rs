//! The first flip's onset against the offset of the simulation clock: the same ramp (both
//! stages from rest at 0 to 180 deg at their speed limit, the default ribbon) started at
//! simulated times from 0 to 12 days. The physics does not depend on the clock's origin;
//! arithmetic on an absolute clock does, through its resolution (its ulp doubles at each
//! power of two seconds). The simulation runs on the time since its last rest, so this
//! prints zeros; on the absolute clock it printed up to -3.9e-6 deg (docs/RELIABILITY.md,
//! "Soak"; `tests/hybrid.rs` holds it to the bit).
//!
//! `cargo run --release --example clock_offset`

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::Simulation;

fn main() {
    let cfg = SimConfig::default_config();
    let mut first = None;
    println!(
        "{:>10} {:>18} {:>14} {:>20}",
        "offset s", "onset deg", "from t = 0", "onset time - offset s"
    );
    for offset in [
        0.0, 1000.0, 4095.0, 4097.0, 8191.0, 8193.0, 16385.0, 65537.0, 262145.0, 1048577.0,
    ] {
        let mut sim = Simulation::new(&cfg).expect("the default ribbon");
        sim.shift_clock(offset);
        sim.command([std::f64::consts::PI; 2]).expect("a finite command");
        while sim.events.is_empty() && sim.time() < offset + 5.0 {
            sim.advance(1e-3).expect("the default ramp");
            sim.catch_up();
        }
        let e = &sim.events[0];
        let onset = e.stage_at_onset[0].to_degrees();
        let base = *first.get_or_insert(onset);
        println!(
            "{offset:>10} {onset:>18.12} {:>14.1e} {:>20.12e}",
            onset - base,
            e.time - offset
        );
    }
}
