//! How well the cubic Hermite of two solved equilibria and their tangents stands for the
//! branch between them: its midpoint against the equilibrium solved there, on the default
//! ribbon (N = 50) at a few points of the paper's sweep, for steps of 0.5 to 4 deg. Printed:
//! the midpoint's largest position error (over R) and twist error (rad), and the errors of the
//! observables evaluated at it: the left stage torque, the left stage force (relative to the
//! largest component) and the total energy (relative). Measured for issue 30's long steps
//! (docs/BENCHMARKS.md, "Sampling is not stepping").
//!
//! `cargo run --release --example hermite_probe`

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::rod::is_twist;
use ribbon_actuator::solver::continuation::Continuation;

#[path = "common/work.rs"]
#[allow(dead_code)]
mod work;

fn main() {
    let cfg = SimConfig::default_config();
    let mut s = work::solver(&cfg);
    let model = s.model.clone();
    let free = model.free_range();
    let r = cfg.ribbon.arch_radius;
    let dir = [1.0, 1.0];
    println!("| at deg | step deg | positions / R | twists rad | torque rel | force rel | energy rel |");
    println!("|---|---|---|---|---|---|---|");
    for at in [30.0f64, 60.0, 100.0] {
        let mut st = model.base_state();
        s.newton(&mut st).unwrap();
        let mut c = Continuation::new(&mut s, &mut st, Default::default());
        c.advance(&mut st, dir, at.to_radians()).unwrap();
        for step in [0.5f64, 1.0, 2.0, 4.0] {
            let h = step.to_radians();
            let mut a = st.clone();
            let ta = c.solver.tangent(&mut a, dir);
            let mut m = a.clone();
            c.advance(&mut m, dir, 0.5 * h).unwrap();
            let mut b = m.clone();
            c.advance(&mut b, dir, 0.5 * h).unwrap();
            let tb = c.solver.tangent(&mut b, dir);
            // The cubic at the middle: (qa + qb) / 2 + h (ta - tb) / 8, with the reference
            // frames of the start (the twists of `b` are of its own frames).
            let mut cubic = a.clone();
            for (k, i) in free.clone().enumerate() {
                cubic.q[i] = 0.5 * (a.q[i] + b.q[i]) + h / 8.0 * (ta[k] - tb[k]);
            }
            cubic.set_stage(&model, m.stage);
            let (mut dx, mut dt) = (0.0f64, 0.0f64);
            for i in free.clone() {
                let d = (cubic.q[i] - m.q[i]).abs();
                if is_twist(i) {
                    dt = dt.max(d);
                } else {
                    dx = dx.max(d / r);
                }
            }
            let om = c.solver.observe(&mut m);
            let oc = c.solver.observe(&mut cubic);
            let f = |o: &ribbon_actuator::observe::Observables| o.wrench[0].force;
            let f_scale = f(&om).iter().fold(0.0f64, |x, y| x.max(y.abs()));
            let df = f(&om).iter().zip(f(&oc)).fold(0.0f64, |x, (p, q)| x.max((p - q).abs()));
            println!(
                "| {at} | {step} | {dx:.1e} | {dt:.1e} | {:.1e} | {:.1e} | {:.1e} |",
                ((om.stage_torque[0] - oc.stage_torque[0]) / om.stage_torque[0]).abs(),
                df / f_scale,
                ((om.energy.total() - oc.energy.total()) / om.energy.total()).abs()
            );
        }
    }
}
