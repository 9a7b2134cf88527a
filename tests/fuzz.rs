//! Property-driven fuzzing of everything the node and `ribbon-sim` take from outside: ROS 2
//! parameter files and `--set` values, the CDR bytes of every message and service request the
//! node deserializes, a `set_parameters` of any name and value, and the solver on random
//! configurations anywhere inside the declared ranges.
//!
//! No input may panic or produce a non-finite number: each gives a value or a typed error.
//! The suite runs a fixed set of cases (a fixed seed) in seconds; `FUZZ_CASES=N` runs N times
//! as many from fresh seeds (`tests/fuzz-campaign`; figures in docs/RELIABILITY.md), and
//! what it finds is kept below as named regression tests.

use proptest::prelude::*;
use proptest::test_runner::Config;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::Simulation;
use ribbon_actuator::params::{PARAMETERS, ParamKind, ParamMap};
use ribbon_actuator::ros::msg;
use ribbon_actuator::ros::node::commands::{check_pair, check_stage};
use ribbon_actuator::ros::node::parameters::check_set;
use ros2_client::ParameterValue;
use std::time::Duration;

/// With `FUZZ_REPORT=FILE`, appends `target outcome` for each case (the campaign's counts).
fn tally(target: &str, outcome: &str) {
    if let Ok(path) = std::env::var("FUZZ_REPORT") {
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
            let _ = writeln!(f, "{target} {outcome}");
        }
    }
}

/// `base` cases from a fixed seed (the suite: the same cases every run, so CI stays
/// deterministic), or with `FUZZ_CASES` set (the longer campaign) that many times more from
/// a fresh seed.
fn config(base: u32) -> Config {
    match std::env::var("FUZZ_CASES").ok().and_then(|v| v.parse::<u32>().ok()) {
        Some(factor) => Config {
            cases: base * factor.max(1),
            ..Config::default()
        },
        None => Config {
            cases: base,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_2026),
            ..Config::default()
        },
    }
}

/// Numbers as a parameter file or `--set` may write them: ordinary, huge, tiny, denormal,
/// special, integers beyond i64, and YAML's spellings of infinity and NaN.
fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|x| format!("{x:e}")),
        (-1e3f64..1e3).prop_map(|x| format!("{x}")),
        any::<i64>().prop_map(|i| i.to_string()),
        Just("99999999999999999999999".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("4.9e-324".to_string()),
        Just("1e-320".to_string()),
        Just(".nan".to_string()),
        Just(".inf".to_string()),
        Just("-.inf".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
    ]
}

/// A YAML value: a number, a string, a bool, a list, or nothing.
fn value_text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => number_text(),
        1 => "[a-z_/]{0,12}",
        1 => prop_oneof![Just("true".to_string()), Just("false".to_string())],
        2 => prop::collection::vec(number_text(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => Just("~".to_string()),
        1 => Just("".to_string()),
        1 => Just("{a: 1}".to_string()),
        1 => "\\PC{0,20}",
    ]
}

/// A parameter name: a declared one, a near miss, or anything.
fn name_text() -> impl Strategy<Value = String> {
    let declared: Vec<String> = PARAMETERS.iter().map(|p| p.name.to_string()).collect();
    prop_oneof![
        6 => prop::sample::select(declared.clone()),
        1 => prop::sample::select(declared).prop_map(|n| format!("{n}x")),
        1 => "[a-z_.]{0,20}",
        1 => "\\PC{0,12}",
    ]
}

/// A ROS 2 parameter file: a top key (the node's, the wildcard, another), `ros__parameters`
/// or not, and groups of leaves as nested maps.
fn parameter_file() -> impl Strategy<Value = String> {
    let top = prop_oneof![
        Just("ribbon_actuator".to_string()),
        Just("/**".to_string()),
        Just("/ns/ribbon_actuator".to_string()),
        "[a-z]{1,8}",
    ];
    let section = prop_oneof![4 => Just("ros__parameters".to_string()), 1 => "[a-z_]{1,10}"];
    let entries = prop::collection::vec((name_text(), value_text()), 0..12);
    (top, section, entries).prop_map(|(top, section, entries)| {
        let mut text = format!("\"{top}\":\n  {section}:\n");
        for (name, value) in entries {
            // Nested as a ROS user writes it: `ribbon:\n  width: 0.01`.
            let parts: Vec<&str> = name.split('.').collect();
            for (depth, p) in parts.iter().enumerate() {
                let indent = "  ".repeat(depth + 2);
                if depth + 1 == parts.len() {
                    text.push_str(&format!("{indent}\"{p}\": {value}\n"));
                } else {
                    text.push_str(&format!("{indent}\"{p}\":\n"));
                }
            }
        }
        text
    })
}

/// Whatever a parameter map accepted builds a configuration or is refused with a reason,
/// and a configuration that builds either makes a rod model or is refused with its range.
fn accepted_config_is_usable_or_refused(p: &ParamMap) {
    if let Ok(cfg) = SimConfig::from_params(p) {
        for x in [
            cfg.ribbon.width,
            cfg.ribbon.thickness,
            cfg.ribbon.arch_radius,
            cfg.ribbon.young_modulus,
            cfg.dt,
            cfg.tolerance,
            cfg.damping.drag,
            cfg.stage.max_speed,
        ] {
            assert!(
                x.is_finite(),
                "an accepted configuration holds a non-finite value: {cfg:?}"
            );
        }
        if let Err(e) = ribbon_actuator::rod::RodModel::new(&cfg) {
            assert!(!e.to_string().is_empty());
        }
    }
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn parameter_files_load_or_are_refused_with_a_reason(text in parameter_file()) {
        let mut p = ParamMap::defaults();
        match p.load_str(&text, "fuzz.yaml") {
            Ok(()) => {
                tally("parameter_file", "loaded");
                accepted_config_is_usable_or_refused(&p)
            }
            Err(e) => {
                tally("parameter_file", "refused");
                prop_assert!(e.to_string().starts_with("fuzz.yaml"), "{e}")
            }
        }
    }

    #[test]
    fn any_text_as_a_parameter_file_is_refused_or_loaded(text in "\\PC{0,200}") {
        let mut p = ParamMap::defaults();
        let loaded = p.load_str(&text, "fuzz.yaml").is_ok();
        tally("any_text_file", if loaded { "loaded" } else { "refused" });
        if loaded {
            accepted_config_is_usable_or_refused(&p);
        }
    }

    #[test]
    fn set_values_are_checked_against_their_declared_range(name in name_text(), value in value_text()) {
        let mut p = ParamMap::defaults();
        match p.set_from_str(&format!("{name}={value}"), "--set") {
            Ok(()) => {
                tally("set_value", "accepted");
                // Accepted means declared; its typed read either passes the declared range
                // or names it.
                prop_assert!(PARAMETERS.iter().any(|s| s.name == name.trim()));
                if let Err(e) = p.check(name.trim()) {
                    prop_assert!(e.to_string().contains(name.trim()), "{e}");
                }
                accepted_config_is_usable_or_refused(&p);
            }
            Err(e) => {
                tally("set_value", "refused");
                prop_assert!(e.to_string().starts_with("--set"), "{e}")
            }
        }
    }

    #[test]
    fn set_parameters_of_any_name_and_value_is_checked(name in name_text(), pick in 0usize..7, x in any::<f64>(), i in any::<i64>(), s in "\\PC{0,16}", a in prop::collection::vec(any::<f64>(), 0..6)) {
        let value = match pick {
            0 => ParameterValue::Double(x),
            1 => ParameterValue::Integer(i),
            2 => ParameterValue::Boolean(i % 2 == 0),
            3 => ParameterValue::String(s),
            4 => ParameterValue::DoubleArray(a),
            5 => ParameterValue::NotSet,
            _ => ParameterValue::IntegerArray(vec![i]),
        };
        let current = ParamMap::defaults();
        let checked = check_set(&current, &name, &value);
        tally("set_parameters", if checked.is_ok() { "accepted" } else { "refused" });
        if let Ok(next) = checked {
            // An accepted change builds a configuration (the node applies it at a reset).
            prop_assert!(SimConfig::from_params(&next).is_ok());
            accepted_config_is_usable_or_refused(&next);
        }
    }
}

/// Deserializes `bytes` as the node's reader would (CDR, either byte order): a value or an
/// error, never a panic.
fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> [Option<T>; 2] {
    [
        cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(bytes)
            .ok()
            .map(|(v, _)| v),
        cdr_encoding::from_bytes::<T, byteorder::BigEndian>(bytes)
            .ok()
            .map(|(v, _)| v),
    ]
}

/// Random bytes, and valid encodings of the node's inputs with bytes flipped, cut or
/// appended (the inputs a broken or hostile peer sends most often).
fn wire_bytes() -> impl Strategy<Value = Vec<u8>> {
    let valid = prop_oneof![
        prop::collection::vec(any::<f64>(), 0..8).prop_map(|data| {
            cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&msg::Float64MultiArray {
                layout: Default::default(),
                data,
            })
            .unwrap()
        }),
        any::<f64>()
            .prop_map(|data| cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&msg::Float64 { data }).unwrap()),
    ];
    let mutated = (
        valid,
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        0usize..64,
        prop::collection::vec(any::<u8>(), 0..16),
    )
        .prop_map(|(mut b, flips, cut, extra)| {
            for (at, v) in flips {
                if !b.is_empty() {
                    let k = at.index(b.len());
                    b[k] = v;
                }
            }
            b.truncate(b.len().saturating_sub(cut % 8));
            b.extend(extra);
            b
        });
    prop_oneof![prop::collection::vec(any::<u8>(), 0..512), mutated]
}

/// Random bytes, and valid `SetParameters` requests (declared and other names, every value
/// type) with bytes flipped, cut or appended.
fn service_bytes() -> impl Strategy<Value = Vec<u8>> {
    let value = prop_oneof![
        any::<f64>().prop_map(ParameterValue::Double),
        any::<i64>().prop_map(ParameterValue::Integer),
        any::<bool>().prop_map(ParameterValue::Boolean),
        "\\PC{0,12}".prop_map(ParameterValue::String),
        prop::collection::vec(any::<f64>(), 0..4).prop_map(ParameterValue::DoubleArray),
        Just(ParameterValue::NotSet),
    ];
    let request = prop::collection::vec((name_text(), value), 0..4).prop_map(|ps| {
        let parameter = ps
            .into_iter()
            .map(|(name, value)| ros2_client::Parameter { name, value }.into())
            .collect();
        cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&ros2_client::rcl_interfaces::SetParametersRequest {
            parameter,
        })
        .unwrap()
    });
    let mutated = (
        request,
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..4),
        0usize..8,
    )
        .prop_map(|(mut b, flips, cut)| {
            for (at, v) in flips {
                if !b.is_empty() {
                    let k = at.index(b.len());
                    b[k] = v;
                }
            }
            b.truncate(b.len().saturating_sub(cut));
            b
        });
    prop_oneof![1 => prop::collection::vec(any::<u8>(), 0..512), 3 => mutated]
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn command_bytes_decode_or_fail_and_only_finite_setpoints_pass(bytes in wire_bytes()) {
        let pairs = decode::<msg::Float64MultiArray>(&bytes);
        tally("cdr_commands", if pairs.iter().any(Option::is_some) { "decoded" } else { "refused" });
        for m in pairs.into_iter().flatten() {
            if let Ok(sp) = check_pair(&m.data) {
                prop_assert!(sp.iter().all(|x| x.is_finite()));
            }
        }
        for m in decode::<msg::Float64>(&bytes).into_iter().flatten() {
            for index in 0..2 {
                if let Ok(x) = check_stage(index, m.data) {
                    prop_assert!(x.is_finite());
                }
            }
        }
        let _ = decode::<msg::TriggerRequest>(&bytes);
    }

    #[test]
    fn parameter_service_requests_decode_or_fail(bytes in service_bytes()) {
        use ros2_client::rcl_interfaces as rcl;
        let _ = decode::<rcl::ListParametersRequest>(&bytes);
        let _ = decode::<rcl::GetParametersRequest>(&bytes);
        let _ = decode::<rcl::GetParameterTypesRequest>(&bytes);
        let _ = decode::<rcl::DescribeParametersRequest>(&bytes);
        let sets = decode::<rcl::SetParametersRequest>(&bytes);
        tally("cdr_set_parameters", if sets.iter().any(Option::is_some) { "decoded" } else { "refused" });
        for req in sets.into_iter().flatten() {
            // What the validator then sees, parameter by parameter.
            let current = ParamMap::defaults();
            for p in req.parameter {
                let value = ParameterValue::from(p.value);
                let _ = check_set(&current, &p.name, &value);
            }
        }
    }
}

/// A configuration anywhere in the declared ranges: each double drawn log-uniformly over many
/// decades on its allowed side (so most are absurd and some sensible), integers within their
/// bounds (the segments capped at 100 to bound the case's work), every choice.
fn declared_config() -> impl Strategy<Value = ParamMap> {
    let leaf = |spec: &'static ribbon_actuator::params::ParamSpec| -> BoxedStrategy<Option<String>> {
        match spec.kind {
            ParamKind::Double { check, .. } => prop_oneof![
                1 => Just(None),
                3 => (-12.0f64..12.0, any::<bool>()).prop_map(move |(e, neg)| {
                    let x = if neg { -(10f64.powf(e)) } else { 10f64.powf(e) };
                    check(x).then(|| format!("{x:e}"))
                }),
            ]
            .boxed(),
            ParamKind::Integer { min, max } => prop_oneof![
                Just(None),
                (min..=max.min(100).max(min)).prop_map(|i| Some(i.to_string()))
            ]
            .boxed(),
            ParamKind::Choice(names) => prop::sample::select(names.to_vec())
                .prop_map(|n| Some(n.to_string()))
                .boxed(),
            _ => Just(None).boxed(),
        }
    };
    let simulation_keys: Vec<&'static ribbon_actuator::params::ParamSpec> = PARAMETERS
        .iter()
        .filter(|p| {
            p.name.starts_with("ribbon.")
                || p.name.starts_with("model.")
                || p.name.starts_with("damping.")
                || p.name.starts_with("stage.")
                || p.name.starts_with("dynamics.")
                || p.name.starts_with("solver.")
        })
        .collect();
    let strategies: Vec<BoxedStrategy<(String, Option<String>)>> = simulation_keys
        .into_iter()
        .map(|s| leaf(s).prop_map(move |v| (s.name.to_string(), v)).boxed())
        .collect();
    strategies.prop_map(|entries| {
        let mut p = ParamMap::defaults();
        for (name, value) in entries.into_iter().filter_map(|(n, v)| v.map(|v| (n, v))) {
            p.set_from_str(&format!("{name}={value}"), "fuzz")
                .expect("a value within the declared range");
        }
        p
    })
}

/// Advances `sim` by `intervals` intervals of `h` (s), every output finite after each; the
/// first typed error ends it.
fn run_intervals(sim: &mut Simulation, h: f64, intervals: usize) -> Result<(), String> {
    for _ in 0..intervals {
        sim.advance(h).map_err(|e| e.to_string())?;
        let o = sim.observe();
        let numbers = [
            o.y0,
            o.stage_torque[0],
            o.stage_torque[1],
            o.energy.elastic(),
            sim.kinetic_energy(),
            sim.time(),
        ];
        assert!(numbers.iter().all(|x| x.is_finite()), "non-finite output {numbers:?}");
    }
    Ok(())
}

/// Runs `work` on a thread of its own and waits at most `limit` for it: a hang is a defect
/// as much as a panic (this is a liveness bound, far above the work's cost, not a timing).
fn within<T: Send + 'static>(limit: Duration, work: impl FnOnce() -> T + Send + 'static) -> Option<T> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)));
    });
    match rx.recv_timeout(limit) {
        Ok(Ok(v)) => Some(v),
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(_) => None,
    }
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn any_declared_configuration_simulates_or_is_refused_with_a_reason(p in declared_config(), command in (-7.0f64..7.0, -7.0f64..7.0)) {
        let cfg = match SimConfig::from_params(&p) {
            Ok(cfg) => cfg,
            Err(e) => {
                tally("solver", "refused-by-validation");
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        let described = format!("{cfg:?}");
        let started = std::time::Instant::now();
        let outcome = within(Duration::from_secs(60), move || -> Result<(), String> {
            let mut sim = Simulation::new(&cfg).map_err(|e| e.to_string())?;
            sim.command([command.0, command.1]).map_err(|e| e.to_string())?;
            // Five intervals of one step's length (the node's control period or less): each
            // bounded, by the declared floors (dt >= 1e-8 s, tolerance >= 1e-10) and by
            // MAX_ADAPTIVE_STEPS (1e4 adaptive steps an interval, about 2.5 s at N = 50).
            run_intervals(&mut sim, cfg.dt.min(1e-3), 5)
        });
        if started.elapsed() > Duration::from_secs(5) {
            tally("solver-slow", &format!("{:.1}s {described}", started.elapsed().as_secs_f64()));
        }
        match outcome {
            None => prop_assert!(false, "no result within 60 s: {described}"),
            Some(Err(why)) => {
                tally("solver", if why.starts_with("base state") || why.contains("range") { "refused-at-start" } else { "typed-error-in-run" });
                prop_assert!(!why.is_empty())
            }
            Some(Ok(())) => tally("solver", "simulated"),
        }
    }
}

/// The case the campaign found (a panic, "a snap began", in the hybrid): a light ribbon
/// (rho = 1.6e-11 kg/m³, so the stages count as fast and two folds are crossed in one
/// update) with a Newton tolerance of 4e10 that accepts anything, commanded to (-6.3, -2.7)
/// rad. The first fold began a snap and the second found it returned; the hybrid then
/// started the dynamics of a snap that no longer existed.
#[test]
fn a_snap_returned_within_one_update_starts_no_dynamics() {
    let mut p = ParamMap::defaults();
    for kv in [
        "damping.kelvin_voigt=1.8707102529843156e-8",
        "model.bending_stiffness=rod",
        "model.segments=59",
        "ribbon.arch_radius=35.37934588974742",
        "ribbon.density=1.5502980166340738e-11",
        "solver.max_iterations=57",
        "solver.tolerance=44430750746.58522",
    ] {
        p.set_from_str(kv, "regression").unwrap();
    }
    let cfg = SimConfig::from_params(&p).unwrap();
    let mut sim = Simulation::new(&cfg).unwrap();
    sim.command([-6.346702114800452, -2.7386189384571726]).unwrap();
    // A typed error is an answer; a panic is not.
    let _ = run_intervals(&mut sim, cfg.dt.min(1e-3), 20);
}

/// The campaign's hang (no result in 60 s): a ribbon 2e-11 m wide under a drag of 1.1e10
/// N s/m² with Newmark, whose adaptive steps fell to the floor (1e-7 of dt): now a typed
/// error once an interval needs more than `MAX_ADAPTIVE_STEPS`, within the liveness bound.
#[test]
fn an_absurdly_stiff_motion_stops_with_a_typed_error_in_bounded_time() {
    let mut p = ParamMap::defaults();
    for kv in [
        "ribbon.width=1.9410615832451518e-11",
        "ribbon.poisson_ratio=-0.30404186421932705",
        "model.segments=83",
        "model.ribbon_stretch=quartic",
        "model.bending_stiffness=plate",
        "damping.drag=11315889726.25505",
        "dynamics.integrator=newmark",
        "dynamics.dt=0.00012003716086113504",
    ] {
        p.set_from_str(kv, "regression").unwrap();
    }
    let cfg = SimConfig::from_params(&p).unwrap();
    let outcome = within(Duration::from_secs(60), move || -> Result<(), String> {
        let mut sim = Simulation::new(&cfg).map_err(|e| e.to_string())?;
        sim.command([1.0, 1.0]).map_err(|e| e.to_string())?;
        run_intervals(&mut sim, cfg.dt.min(1e-3), 20)
    });
    match outcome {
        None => panic!("no result within 60 s"),
        Some(Err(why)) => eprintln!("typed error: {why}"),
        Some(Ok(())) => {}
    }
}
