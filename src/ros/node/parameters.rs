//! The parameter bridge: the node's parameters declared to ros2-client's parameter services,
//! each `set_parameters` checked as the start-up parameters are (an unknown name, a wrong
//! type, a value out of range or a configuration that cannot be simulated is refused with
//! the reason), and an accepted change handed to the simulation for its next reset.

use super::sim_thread::Link;
use crate::config::SimConfig;
use crate::params::{ParamMap, ParamValue, spec};
use ros2_client::{NodeOptions, ParameterValue};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Parameters that only start-up reads: a later set is refused, with the reason.
pub const START_UP_ONLY: [&str; 1] = ["record.path"];

/// A parameter value of this crate as ros2-client's.
pub fn to_ros(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(x) => ParameterValue::Double(*x),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
    }
}

/// A ros2-client parameter value as this crate's, if it is of a type the node declares.
pub fn from_ros(v: &ParameterValue) -> Option<ParamValue> {
    Some(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(x) => ParamValue::Double(*x),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        _ => return None,
    })
}

/// `current` with `name` set to `value`, if the node accepts it: a declared name, a value
/// of a declared type within its range, and a configuration that builds; otherwise why not.
pub fn check_set(current: &ParamMap, name: &str, value: &ParameterValue) -> Result<ParamMap, String> {
    if spec(name).is_none() {
        return Err(format!("unknown parameter '{name}'"));
    }
    let v = from_ros(value).ok_or(format!("{name}: unsupported parameter type"))?;
    let mut trial = current.clone();
    trial.set(name, v, "set_parameters").map_err(|e| e.to_string())?;
    trial.check(name).map_err(|e| e.to_string())?;
    SimConfig::from_params(&trial).map_err(|e| e.to_string())?;
    Ok(trial)
}

/// The node options that declare `params` and serve them. Call the returned function once
/// the node exists: the declarations themselves go through the set action, and only later
/// sets are news for the simulation on `link`.
pub fn options(params: &ParamMap, link: Arc<Link>) -> (NodeOptions, impl FnOnce()) {
    let current = Arc::new(Mutex::new(params.clone()));
    let mut options = NodeOptions::new().enable_rosout(true).start_parameter_services(true);
    for (name, value, _) in params.iter() {
        options = options.declare_parameter(name, to_ros(value));
    }
    let validator_params = current.clone();
    let started = Arc::new(AtomicBool::new(false));
    let validator_started = started.clone();
    options = options.parameter_validator(Box::new(move |name, value| {
        if validator_started.load(Ordering::SeqCst) && START_UP_ONLY.contains(&name) {
            return Err(format!(
                "{name} is read at start-up only (restart the node with the new value)"
            ));
        }
        let now = validator_params.lock().unwrap_or_else(|e| e.into_inner()).clone();
        check_set(&now, name, value).map(drop)
    }));
    let action_started = started.clone();
    options = options.parameter_set_action(Box::new(move |name, value| {
        let v = from_ros(value).ok_or(format!("{name}: unsupported parameter type"))?;
        let mut p = current.lock().unwrap_or_else(|e| e.into_inner());
        p.set(name, v, "set_parameters").map_err(|e| e.to_string())?;
        if action_started.load(Ordering::SeqCst) {
            link.lock().params = Some(p.clone());
            link.wake();
            crate::log_line!("ribbon_actuator: parameter {name} set; it applies at the next reset");
        }
        Ok(())
    }));
    (options, move || started.store(true, Ordering::SeqCst))
}
