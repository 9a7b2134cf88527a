//! Profiling driver: 2000 Hessian-level evaluations at N = 50 (for callgrind or perf).
use ribbon_actuator::config::{RibbonStretchForm, SimConfig};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::rod::energy::{Evaluation, Level, evaluate};
fn main() {
    let mut cfg = SimConfig::default_config();
    cfg.ribbon_stretch = RibbonStretchForm::Off;
    let model = RodModel::new(&cfg).unwrap();
    let mut st = model.base_state();
    st.set_stage(&model, [0.5, 0.5]);
    let mut ev = Evaluation::new(&model);
    let t = std::time::Instant::now();
    for _ in 0..2000 {
        evaluate(&model, &st, &st.q, Level::Hessian, &mut ev);
    }
    println!(
        "{:.2} us per Hessian evaluation",
        t.elapsed().as_secs_f64() * 1e6 / 2000.0
    );
}
