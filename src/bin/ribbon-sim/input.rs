//! Input checks: the configuration from a parameter file and `--set`, and clap value parsers
//! for the options, each refusing with the range it wants (clap exits 2 and names the
//! option).

use ribbon_actuator::config::{Method, SimConfig};
use ribbon_actuator::params::ParamMap;
use std::path::PathBuf;

/// An input error: printed, exit status 2.
pub struct InputError(pub String);

/// The configuration of the built-in defaults, then the parameter file `config`, then each
/// `--set KEY=VALUE`.
pub fn config_of(config: &Option<PathBuf>, set: &[String]) -> Result<SimConfig, InputError> {
    let mut params = ParamMap::defaults();
    if let Some(path) = config {
        params.load_file(path).map_err(|e| InputError(e.to_string()))?;
    }
    for s in set {
        params.set_from_str(s, "--set").map_err(|e| InputError(e.to_string()))?;
    }
    SimConfig::from_params(&params).map_err(|e| InputError(e.to_string()))
}

/// The value, or `None` after printing why the input is invalid.
pub fn valid<T>(checked: Result<T, InputError>) -> Option<T> {
    match checked {
        Ok(cfg) => Some(cfg),
        Err(InputError(msg)) => {
            eprintln!("ribbon-sim: invalid input: {msg}");
            None
        }
    }
}

/// A stage path's direction: max-norm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction(pub [f64; 2]);

/// `--direction DL,DR`: two finite numbers, not both zero, scaled to max-norm 1.
pub fn direction(text: &str) -> Result<Direction, String> {
    let bad = || "must be DL,DR, two finite numbers not both 0".to_string();
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [l, r] = parts.as_slice() else { return Err(bad()) };
    let (l, r): (f64, f64) = (l.parse().map_err(|_| bad())?, r.parse().map_err(|_| bad())?);
    let n = l.abs().max(r.abs());
    if !(l.is_finite() && r.is_finite() && n > 0.0) {
        return Err(bad());
    }
    Ok(Direction([l / n, r / n]))
}

/// A number from `text` that passes `ok`, or the range `wanted`.
fn number(text: &str, ok: impl Fn(f64) -> bool, wanted: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if ok(x) => Ok(x),
        _ => Err(format!("must be {wanted}")),
    }
}

/// `sweep --to-deg`: the path's end (deg), up to ten turns.
pub fn sweep_to_deg(text: &str) -> Result<f64, String> {
    number(
        text,
        |x| x.is_finite() && (0.0..=3600.0).contains(&x),
        "finite and in [0, 3600]",
    )
}

/// `sweep --step-deg`: the sampling step (deg).
pub fn step_deg(text: &str) -> Result<f64, String> {
    number(text, |x| x.is_finite() && x > 0.0 && x <= 10.0, "finite and in (0, 10]")
}

/// `run --to-deg`: the ramp's end (deg), either way, up to ten turns.
pub fn run_to_deg(text: &str) -> Result<f64, String> {
    number(
        text,
        |x| x.is_finite() && x.abs() <= 3600.0,
        "finite and in [-3600, 3600]",
    )
}

/// `run --rate`: the setpoints' ramp rate (deg/s).
pub fn rate(text: &str) -> Result<f64, String> {
    number(text, |x| x.is_finite() && x > 0.0, "finite and > 0 (deg/s)")
}

/// `run --dt`: the time step (s).
pub fn dt(text: &str) -> Result<f64, String> {
    number(
        text,
        |x| x.is_finite() && x > 0.0 && x <= 1.0,
        "finite and in (0, 1] (s)",
    )
}

/// `map --horizon-deg`: the longest travel along a ray (deg).
pub fn horizon_deg(text: &str) -> Result<f64, String> {
    number(
        text,
        |x| x.is_finite() && x > 0.0 && x <= 720.0,
        "finite and in (0, 720]",
    )
}

/// `map --rays`: rays per branch.
pub fn rays(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (4..=3600).contains(&n) => Ok(n),
        _ => Err("must be in [4, 3600]".to_string()),
    }
}

/// `--jobs`: threads, in [1, 1024].
pub fn jobs(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err("must be a whole number of threads in [1, 1024]".to_string()),
    }
}

/// `run --integrator`: one of [`Method::NAMES`].
pub fn method(text: &str) -> Result<Method, String> {
    text.parse()
}

/// `sweep --at-deg A,B,...`: the stage angles of the pictures (deg), finite, at most 48.
pub fn angles_deg(text: &str) -> Result<Vec<f64>, String> {
    let bad = || "must be a list of finite angles in deg, e.g. 0,60,110,119,150,180 (at most 48)".to_string();
    let values: Vec<f64> = text
        .split(',')
        .map(|a| a.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    if values.is_empty() || values.len() > 48 || values.iter().any(|a| !a.is_finite()) {
        return Err(bad());
    }
    Ok(values)
}

/// `--views front,top,oblique`: the views of a picture, at least one, none twice.
pub fn views(text: &str) -> Result<Vec<ribbon_actuator::picture::View>, String> {
    let bad = || "must be a list of front, top, oblique (each at most once)".to_string();
    let views: Vec<_> = text
        .split(',')
        .map(|v| ribbon_actuator::picture::View::parse(v).ok_or_else(bad))
        .collect::<Result<_, _>>()?;
    let distinct = views.iter().enumerate().all(|(i, v)| !views[..i].contains(v));
    if views.is_empty() || !distinct {
        return Err(bad());
    }
    Ok(views)
}

/// `--layout panels|overlay`.
pub fn layout(text: &str) -> Result<ribbon_actuator::picture::Layout, String> {
    ribbon_actuator::picture::Layout::parse(text).ok_or_else(|| "must be panels or overlay".to_string())
}

/// `run --frames K`, `--animation-frames K`: frames of a picture or an animation, 1 to 400.
pub fn frames(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=400).contains(&n) => Ok(n),
        _ => Err("must be in [1, 400]".to_string()),
    }
}

/// `run --every S`: the interval between the pictures' frames (s of simulated time).
pub fn every(text: &str) -> Result<f64, String> {
    number(text, |x| x.is_finite() && x > 0.0, "finite and > 0 (s)")
}
