//! Parameters: the declared table, ROS 2 parameter files, `KEY=VALUE` overrides, and the
//! validated [`SimConfig`] built from them.
//!
//! Names are the ROS dotted names (`ribbon.width`, `model.segments`, ...). A parameter file
//! is the ROS 2 format:
//!
//! ```yaml
//! ribbon_actuator:
//!   ros__parameters:
//!     ribbon:
//!       width: 0.008
//! ```
//!
//! Nested maps flatten to dotted names. The node name key may also be the wildcard `/**`.
//! Every key must be declared in [`PARAMETERS`]; values are checked against their declared
//! type and range when the [`SimConfig`] is built.

use crate::ribbon::Ribbon;
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::fmt;
use thiserror::Error;
use yaml_rust2::{Yaml, YamlLoader};

pub use crate::config::{
    BendingStiffness, DampingParams, Method, RibbonStretchForm, SimConfig, SolverParams, StageParams,
};

/// The name of the node, and so of the top-level key of its parameter files.
pub const NODE_NAME: &str = "ribbon_actuator";

/// A parameter value, as ROS 2 types them.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (i64).
    Integer(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    String(String),
    /// `double_array`.
    DoubleArray(Vec<f64>),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{x}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
            ParamValue::DoubleArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// The declared type and allowed range of a parameter.
#[derive(Debug, Clone, Copy)]
pub enum ParamKind {
    /// A finite double; `range` says in words which values are allowed, `check` decides.
    Double {
        /// Allowed values, in words.
        range: &'static str,
        /// Accepts the allowed values.
        check: fn(f64) -> bool,
    },
    /// An integer with a lower bound.
    Integer {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// Three finite doubles.
    Vector3,
    /// `true` or `false`.
    Bool,
    /// One of a fixed list of strings.
    Choice(&'static [&'static str]),
    /// A free string; `range` says in words which values are allowed, `check` decides.
    Text {
        /// Allowed values, in words.
        range: &'static str,
        /// Accepts the allowed values.
        check: fn(&str) -> bool,
    },
}

/// One declared parameter.
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// ROS dotted name.
    pub name: &'static str,
    /// Type and range.
    pub kind: ParamKind,
    /// Default value, as a YAML scalar or flow sequence.
    pub default: &'static str,
    /// One line for humans, with the unit.
    pub doc: &'static str,
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

fn poisson(x: f64) -> bool {
    x.is_finite() && x > -1.0 && x <= 0.5
}

fn frame_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
}

fn tolerance(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x <= 0.1
}

fn rate(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x <= 1000.0
}

/// The names of the node's clock modes.
pub const CLOCK_MODES: &[&str] = &["realtime", "fast"];

/// The names of the time integrators (see [`crate::dynamics`]).
pub const INTEGRATORS: &[&str] = &Method::NAMES;

/// The names of the section's bending stiffness choices (see [`BendingStiffness`]).
pub const BENDING_STIFFNESSES: &[&str] = &["rod", "plate", "auto"];

/// The names of the ribbon in-plane stretching forms (see [`crate::rod::energy`]).
pub const RIBBON_STRETCH_FORMS: &[&str] = &["off", "quartic", "quartic-1mnu", "saturating", "auto"];

/// Every parameter the simulation core reads.
pub const PARAMETERS: &[ParamSpec] = &[
    ParamSpec {
        name: "ribbon.width",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "0.008",
        doc: "ribbon width w (m)",
    },
    ParamSpec {
        name: "ribbon.thickness",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "0.0002",
        doc: "ribbon thickness h (m)",
    },
    ParamSpec {
        name: "ribbon.arch_radius",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "0.108",
        doc: "radius R of the semicircular arch; the ribbon length is pi R (m)",
    },
    ParamSpec {
        name: "ribbon.young_modulus",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "200.0e9",
        doc: "Young modulus E (Pa)",
    },
    ParamSpec {
        name: "ribbon.poisson_ratio",
        kind: ParamKind::Double {
            range: "finite and in (-1, 0.5]",
            check: poisson,
        },
        default: "0.3",
        doc: "Poisson ratio nu (1)",
    },
    ParamSpec {
        name: "ribbon.density",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "7900.0",
        doc: "mass density rho (kg/m^3)",
    },
    ParamSpec {
        name: "model.segments",
        kind: ParamKind::Integer { min: 4, max: 100_000 },
        default: "50",
        doc: "number N of rod segments of the arch between the clamp centres (1)",
    },
    ParamSpec {
        name: "model.gravity",
        kind: ParamKind::Vector3,
        default: "[0.0, 0.0, 0.0]",
        doc: "gravitational acceleration in the lab frame (m/s^2)",
    },
    ParamSpec {
        name: "model.ribbon_stretch",
        kind: ParamKind::Choice(RIBBON_STRETCH_FORMS),
        default: "auto",
        doc: "ribbon in-plane stretching term: off | quartic | quartic-1mnu | saturating | auto",
    },
    ParamSpec {
        name: "model.bending_stiffness",
        kind: ParamKind::Choice(BENDING_STIFFNESSES),
        default: "auto",
        doc: "easy-axis bending stiffness: rod (E h^3 w / 12) | plate (E h^3 w / (12 (1 - nu^2))) | auto (plate where w^2/(R h) > 10 and nu > 0.21, see docs/model.md)",
    },
    ParamSpec {
        name: "damping.drag",
        kind: ParamKind::Double {
            range: "finite and >= 0",
            check: non_negative,
        },
        default: "0.1",
        doc: "isotropic drag: force per unit length per velocity (N s/m^2)",
    },
    ParamSpec {
        name: "damping.kelvin_voigt",
        kind: ParamKind::Double {
            range: "finite and >= 0",
            check: non_negative,
        },
        default: "0.0",
        doc: "Kelvin-Voigt internal viscosity: relaxation time of the strains (s)",
    },
    ParamSpec {
        name: "stage.max_speed",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "3.141592653589793",
        doc: "largest angular speed of a stage (rad/s)",
    },
    ParamSpec {
        name: "stage.max_acceleration",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "62.83185307179586",
        doc: "largest angular acceleration of a stage (rad/s^2)",
    },
    ParamSpec {
        name: "dynamics.integrator",
        kind: ParamKind::Choice(INTEGRATORS),
        default: "hybrid",
        doc: "time integration: implicit-euler | bdf2 | newmark | symplectic | hybrid",
    },
    ParamSpec {
        name: "dynamics.dt",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "2.0e-3",
        doc: "the longest time step of the implicit integrators with dynamics.adaptive, else their fixed step (s); symplectic needs dt below its stability limit, about the axial wave's crossing time of a segment",
    },
    ParamSpec {
        name: "dynamics.adaptive",
        kind: ParamKind::Bool,
        default: "true",
        doc: "adaptive, error-controlled steps of the implicit integrators (at most dynamics.dt); false: fixed steps of dynamics.dt",
    },
    ParamSpec {
        name: "dynamics.tolerance",
        kind: ParamKind::Double {
            range: "finite and in (0, 0.1]",
            check: tolerance,
        },
        default: "1.0e-4",
        doc: "local error allowed per adaptive step: the largest error of a node position relative to R, or of a twist in rad",
    },
    ParamSpec {
        name: "clock.mode",
        kind: ParamKind::Choice(CLOCK_MODES),
        default: "realtime",
        doc: "node clock: realtime (paced to the wall clock) | fast (as fast as it goes, publishing /clock)",
    },
    ParamSpec {
        name: "frame_id",
        kind: ParamKind::Text {
            range: "a non-empty frame name ([A-Za-z0-9_/])",
            check: frame_name,
        },
        default: "ribbon_base",
        doc: "frame of the centerline poses and the wrenches",
    },
    ParamSpec {
        name: "iceoryx2.enabled",
        kind: ParamKind::Bool,
        default: "true",
        doc: "node: publish the full state every simulation step, zero-copy, on the iceoryx2 service <node>/state",
    },
    ParamSpec {
        name: "rate.joint_states",
        kind: ParamKind::Double {
            range: "finite and in (0, 1000]",
            check: rate,
        },
        default: "100.0",
        doc: "publishing rate of joint_states (Hz)",
    },
    ParamSpec {
        name: "rate.state",
        kind: ParamKind::Double {
            range: "finite and in (0, 1000]",
            check: rate,
        },
        default: "100.0",
        doc: "publishing rate of state and the stage wrenches (Hz)",
    },
    ParamSpec {
        name: "rate.centerline",
        kind: ParamKind::Double {
            range: "finite and in (0, 1000]",
            check: rate,
        },
        default: "30.0",
        doc: "publishing rate of centerline (Hz)",
    },
    ParamSpec {
        name: "command.max_angle",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "62.83185307179586",
        doc: "largest accepted |stage setpoint| (rad); beyond it a command is clamped and counted",
    },
    ParamSpec {
        name: "solver.tolerance",
        kind: ParamKind::Double {
            range: "finite and > 0",
            check: positive,
        },
        default: "1.0e-9",
        doc: "Newton convergence: the last step's largest component, relative to R and in rad (1)",
    },
    ParamSpec {
        name: "solver.max_iterations",
        kind: ParamKind::Integer { min: 1, max: 100_000 },
        default: "200",
        doc: "most Newton iterations for one equilibrium (1)",
    },
];

/// Looks a parameter up in [`PARAMETERS`].
pub fn spec(name: &str) -> Option<&'static ParamSpec> {
    PARAMETERS.iter().find(|p| p.name == name)
}

/// A parameter problem, naming the file (if any), the key and what is wrong.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// Path of the file.
        file: String,
        /// The OS error.
        reason: String,
    },
    /// The file is not valid YAML or not a ROS 2 parameter file.
    #[error("{file}: {reason}")]
    Malformed {
        /// Path of the file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// A key that is not declared.
    #[error("{origin}: unknown parameter '{key}' (known: {known})")]
    Unknown {
        /// File path or `--set`.
        origin: String,
        /// The key.
        key: String,
        /// The declared names.
        known: String,
    },
    /// A value of the wrong type or outside its range.
    #[error("{origin}: parameter '{key}' = {value}: must be {expected}")]
    Invalid {
        /// File path, `--set` or `default`.
        origin: String,
        /// The key.
        key: String,
        /// The value that was given.
        value: String,
        /// What is allowed.
        expected: String,
    },
}

/// Raw parameter values by dotted name, each remembering where it came from.
#[derive(Debug, Clone, Default)]
pub struct ParamMap {
    values: BTreeMap<String, (ParamValue, String)>,
}

impl ParamMap {
    /// The declared defaults.
    pub fn defaults() -> Self {
        let mut map = Self::default();
        for p in PARAMETERS {
            let value = yaml_scalar_value(&YamlLoader::load_from_str(p.default).expect("default")[0])
                .expect("declared defaults are valid");
            map.values.insert(p.name.to_string(), (value, "default".into()));
        }
        map
    }

    /// Sets one value; the key must be declared.
    pub fn set(&mut self, key: &str, value: ParamValue, origin: &str) -> Result<(), ConfigError> {
        if spec(key).is_none() {
            return Err(unknown(origin, key));
        }
        self.values.insert(key.to_string(), (value, origin.to_string()));
        Ok(())
    }

    /// Parses `KEY=VALUE` (VALUE a YAML scalar or flow sequence) and sets it.
    pub fn set_from_str(&mut self, assignment: &str, origin: &str) -> Result<(), ConfigError> {
        let (key, text) = assignment.split_once('=').ok_or_else(|| ConfigError::Invalid {
            origin: origin.into(),
            key: assignment.into(),
            value: String::new(),
            expected: "of the form KEY=VALUE".into(),
        })?;
        let key = key.trim();
        if spec(key).is_none() {
            return Err(unknown(origin, key));
        }
        let invalid = |why: String| ConfigError::Invalid {
            origin: origin.into(),
            key: key.into(),
            value: text.into(),
            expected: why,
        };
        let docs = YamlLoader::load_from_str(text).map_err(|e| invalid(format!("a YAML value ({e})")))?;
        let doc = docs.first().ok_or_else(|| invalid("a value".into()))?;
        let value = yaml_scalar_value(doc).ok_or_else(|| invalid("a number, string, bool or list".into()))?;
        self.set(key, value, origin)
    }

    /// Reads a ROS 2 parameter file and sets every value in it.
    pub fn load_file(&mut self, path: &std::path::Path) -> Result<(), ConfigError> {
        self.load_file_for(path, NODE_NAME)
    }

    /// [`ParamMap::load_file`] for a node named `node` (its own key, `ribbon_actuator` or
    /// `/**` at the top of the file).
    pub fn load_file_for(&mut self, path: &std::path::Path, node: &str) -> Result<(), ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        self.load_str_for(&text, &file, node)
    }

    /// Parses the text of a ROS 2 parameter file; `file` names it in errors.
    pub fn load_str(&mut self, text: &str, file: &str) -> Result<(), ConfigError> {
        self.load_str_for(text, file, NODE_NAME)
    }

    /// [`ParamMap::load_str`] for a node named `node`.
    pub fn load_str_for(&mut self, text: &str, file: &str, node_name: &str) -> Result<(), ConfigError> {
        let malformed = |reason: String| ConfigError::Malformed {
            file: file.to_string(),
            reason,
        };
        let docs = YamlLoader::load_from_str(text).map_err(|e| malformed(format!("not valid YAML: {e}")))?;
        let doc = docs.first().ok_or_else(|| malformed("empty file".into()))?;
        let top = doc
            .as_hash()
            .ok_or_else(|| malformed(format!("expected a map with the node name '{NODE_NAME}' at the top")))?;
        for (node, body) in top {
            let node = node.as_str().unwrap_or("");
            let bare = node.rsplit('/').next().unwrap_or(node);
            if node != "/**" && bare != NODE_NAME && bare != node_name {
                return Err(malformed(format!(
                    "top-level key '{node}' is not this node ('{node_name}' or '/**')"
                )));
            }
            let params = body
                .as_hash()
                .and_then(|h| h.get(&Yaml::String("ros__parameters".into())))
                .ok_or_else(|| malformed(format!("'{node}' has no 'ros__parameters' map")))?;
            if body.as_hash().map(|h| h.len()) != Some(1) {
                return Err(malformed(format!("'{node}' must hold only 'ros__parameters'")));
            }
            let mut flat = Vec::new();
            flatten(params, String::new(), &mut flat).map_err(malformed)?;
            for (key, yaml) in flat {
                let value = yaml_scalar_value(yaml).ok_or_else(|| ConfigError::Invalid {
                    origin: file.into(),
                    key: key.clone(),
                    value: format!("{yaml:?}"),
                    expected: "a number, string, bool or list of numbers".into(),
                })?;
                self.set(&key, value, file)?;
            }
        }
        Ok(())
    }

    /// Every value with its origin, by name.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParamValue, &str)> {
        self.values.iter().map(|(k, (v, o))| (k.as_str(), v, o.as_str()))
    }

    fn get(&self, key: &str) -> (&ParamValue, &str) {
        let (v, o) = self.values.get(key).expect("every declared key has a default");
        (v, o.as_str())
    }

    fn invalid(&self, key: &str, expected: impl Into<String>) -> ConfigError {
        let (v, o) = self.get(key);
        ConfigError::Invalid {
            origin: o.into(),
            key: key.into(),
            value: v.to_string(),
            expected: expected.into(),
        }
    }

    /// A double parameter, checked against its declared range.
    pub fn double(&self, key: &str) -> Result<f64, ConfigError> {
        let Some(ParamSpec {
            kind: ParamKind::Double { range, check },
            ..
        }) = spec(key)
        else {
            panic!("{key} is not a declared double");
        };
        let x = match self.get(key).0 {
            ParamValue::Double(x) => *x,
            ParamValue::Integer(i) => *i as f64,
            _ => return Err(self.invalid(key, format!("a double, {range}"))),
        };
        if check(x) {
            Ok(x)
        } else {
            Err(self.invalid(key, *range))
        }
    }

    /// An integer parameter, checked against its declared range.
    pub fn integer(&self, key: &str) -> Result<i64, ConfigError> {
        let Some(ParamSpec {
            kind: ParamKind::Integer { min, max },
            ..
        }) = spec(key)
        else {
            panic!("{key} is not a declared integer");
        };
        match self.get(key).0 {
            ParamValue::Integer(i) if (*min..=*max).contains(i) => Ok(*i),
            _ => Err(self.invalid(key, format!("an integer in [{min}, {max}]"))),
        }
    }

    /// A 3-vector parameter of finite doubles.
    pub fn vector3(&self, key: &str) -> Result<Vector3<f64>, ConfigError> {
        match self.get(key).0 {
            ParamValue::DoubleArray(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
                Ok(Vector3::new(v[0], v[1], v[2]))
            }
            _ => Err(self.invalid(key, "a list of 3 finite numbers")),
        }
    }

    /// A boolean parameter.
    pub fn boolean(&self, key: &str) -> Result<bool, ConfigError> {
        match self.get(key).0 {
            ParamValue::Bool(b) => Ok(*b),
            _ => Err(self.invalid(key, "true or false")),
        }
    }

    /// A free-text parameter, checked.
    pub fn text(&self, key: &str) -> Result<&str, ConfigError> {
        let Some(ParamSpec {
            kind: ParamKind::Text { range, check },
            ..
        }) = spec(key)
        else {
            panic!("{key} is not a declared text");
        };
        match self.get(key).0 {
            ParamValue::String(s) if check(s) => Ok(s),
            _ => Err(self.invalid(key, *range)),
        }
    }

    /// A choice parameter.
    pub fn choice(&self, key: &str) -> Result<&str, ConfigError> {
        let Some(ParamSpec {
            kind: ParamKind::Choice(options),
            ..
        }) = spec(key)
        else {
            panic!("{key} is not a declared choice");
        };
        match self.get(key).0 {
            ParamValue::String(s) if options.contains(&s.as_str()) => Ok(s),
            _ => Err(self.invalid(key, format!("one of {}", options.join(" | ")))),
        }
    }
}

fn unknown(origin: &str, key: &str) -> ConfigError {
    ConfigError::Unknown {
        origin: origin.into(),
        key: key.into(),
        known: PARAMETERS.iter().map(|p| p.name).collect::<Vec<_>>().join(", "),
    }
}

fn flatten<'a>(node: &'a Yaml, prefix: String, out: &mut Vec<(String, &'a Yaml)>) -> Result<(), String> {
    match node {
        Yaml::Hash(h) => {
            for (k, v) in h {
                let k = k
                    .as_str()
                    .ok_or_else(|| format!("key {k:?} under '{prefix}' is not a string"))?;
                let name = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(v, name, out)?;
            }
            Ok(())
        }
        _ => {
            out.push((prefix, node));
            Ok(())
        }
    }
}

fn yaml_scalar_value(y: &Yaml) -> Option<ParamValue> {
    Some(match y {
        Yaml::Boolean(b) => ParamValue::Bool(*b),
        Yaml::Integer(i) => ParamValue::Integer(*i),
        Yaml::Real(_) => ParamValue::Double(y.as_f64()?),
        Yaml::String(s) => ParamValue::String(s.clone()),
        Yaml::Array(a) => ParamValue::DoubleArray(
            a.iter()
                .map(|v| match v {
                    Yaml::Integer(i) => Some(*i as f64),
                    Yaml::Real(_) => v.as_f64(),
                    _ => None,
                })
                .collect::<Option<Vec<_>>>()?,
        ),
        _ => return None,
    })
}

impl ParamMap {
    /// Checks one parameter's value against its declaration.
    pub fn check(&self, key: &str) -> Result<(), ConfigError> {
        match spec(key).map(|p| p.kind) {
            None => Err(unknown("check", key)),
            Some(ParamKind::Double { .. }) => self.double(key).map(|_| ()),
            Some(ParamKind::Integer { .. }) => self.integer(key).map(|_| ()),
            Some(ParamKind::Vector3) => self.vector3(key).map(|_| ()),
            Some(ParamKind::Choice(_)) => self.choice(key).map(|_| ()),
            Some(ParamKind::Text { .. }) => self.text(key).map(|_| ()),
            Some(ParamKind::Bool) => self.boolean(key).map(|_| ()),
        }
    }
}

impl SimConfig {
    /// Builds and validates a configuration from raw values.
    pub fn from_params(p: &ParamMap) -> Result<Self, ConfigError> {
        let ribbon = Ribbon {
            width: p.double("ribbon.width")?,
            thickness: p.double("ribbon.thickness")?,
            arch_radius: p.double("ribbon.arch_radius")?,
            young_modulus: p.double("ribbon.young_modulus")?,
            poisson_ratio: p.double("ribbon.poisson_ratio")?,
            density: p.double("ribbon.density")?,
        };
        let mut cfg = Self {
            ribbon,
            segments: p.integer("model.segments")? as usize,
            gravity: Vector3::zeros(),
            gravity_requested: p.vector3("model.gravity")?,
            ribbon_stretch: RibbonStretchForm::Off,
            // A checked choice: `auto` or one of the names.
            ribbon_stretch_choice: RibbonStretchForm::from_name(p.choice("model.ribbon_stretch")?),
            bending_stiffness: crate::config::BendingStiffness::Rod,
            bending_stiffness_choice: crate::config::BendingStiffness::from_name(p.choice("model.bending_stiffness")?),
            solver: SolverParams {
                tolerance: p.double("solver.tolerance")?,
                max_iterations: p.integer("solver.max_iterations")? as usize,
            },
            damping: DampingParams {
                drag: p.double("damping.drag")?,
                kelvin_voigt: p.double("damping.kelvin_voigt")?,
            },
            stage: StageParams {
                max_speed: p.double("stage.max_speed")?,
                max_acceleration: p.double("stage.max_acceleration")?,
            },
            // The choice was checked against INTEGRATORS, which is Method::NAMES.
            integrator: p
                .choice("dynamics.integrator")?
                .parse()
                .expect("every name in INTEGRATORS is a Method"),
            dt: p.double("dynamics.dt")?,
            adaptive: p.boolean("dynamics.adaptive")?,
            tolerance: p.double("dynamics.tolerance")?,
        };
        crate::scene::resolve(&mut cfg);
        Ok(cfg)
    }

    /// The defaults of [`PARAMETERS`].
    pub fn default_config() -> Self {
        Self::from_params(&ParamMap::defaults()).expect("defaults are valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_integrator_name_is_a_method_and_back() {
        for name in INTEGRATORS {
            let m = Method::from_name(name).expect(name);
            assert_eq!(m.name(), *name);
            assert_eq!(name.parse::<Method>(), Ok(m));
        }
        assert!("hybird".parse::<Method>().unwrap_err().contains("hybird"));
        let mut p = ParamMap::defaults();
        p.set_from_str("dynamics.integrator=bdf2", "--set").unwrap();
        assert_eq!(
            SimConfig::from_params(&p).unwrap().integrator,
            Method::Integrator(crate::config::Integrator::Bdf2)
        );
    }

    #[test]
    fn every_declared_choice_of_form_and_stiffness_is_a_value_or_auto() {
        for name in RIBBON_STRETCH_FORMS {
            let form = RibbonStretchForm::from_name(name);
            assert_eq!(form.is_none(), *name == "auto", "{name}");
            assert!(form.is_none_or(|f| f.name() == *name));
        }
        for name in BENDING_STIFFNESSES {
            let b = crate::config::BendingStiffness::from_name(name);
            assert_eq!(b.is_none(), *name == "auto", "{name}");
            assert!(b.is_none_or(|b| b.name() == *name));
        }
    }

    #[test]
    fn defaults_are_the_narrow_steel_ribbon_and_the_cores_default() {
        let c = SimConfig::default_config();
        assert_eq!(c.ribbon, Ribbon::narrow_steel());
        assert_eq!(c.segments, 50);
        // The declared defaults and the core's own are one configuration.
        assert_eq!(c, SimConfig::default());
    }

    #[test]
    fn nested_file_flattens_and_unknown_key_is_named() {
        let mut p = ParamMap::defaults();
        p.load_str(
            "ribbon_actuator:\n  ros__parameters:\n    ribbon:\n      width: 0.015\n    model:\n      segments: 60\n",
            "f.yaml",
        )
        .unwrap();
        let c = SimConfig::from_params(&p).unwrap();
        assert_eq!(c.ribbon.width, 0.015);
        assert_eq!(c.segments, 60);
        let err = p
            .load_str(
                "ribbon_actuator:\n  ros__parameters:\n    ribbon:\n      widht: 1.0\n",
                "g.yaml",
            )
            .unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("g.yaml") && msg.contains("ribbon.widht"), "{msg}");
    }

    #[test]
    fn out_of_range_values_name_key_and_range() {
        for (set, key, range) in [
            ("ribbon.thickness=0", "ribbon.thickness", "> 0"),
            ("ribbon.poisson_ratio=0.6", "ribbon.poisson_ratio", "(-1, 0.5]"),
            ("ribbon.width=.nan", "ribbon.width", "finite"),
            ("model.segments=3", "model.segments", "[4, "),
            ("model.ribbon_stretch=cubic", "model.ribbon_stretch", "saturating"),
        ] {
            let mut p = ParamMap::defaults();
            p.set_from_str(set, "--set").unwrap();
            let msg = SimConfig::from_params(&p).unwrap_err().to_string();
            assert!(msg.contains(key) && msg.contains(range), "{set}: {msg}");
        }
    }

    #[test]
    fn malformed_files_are_refused_with_the_file_name() {
        for text in [
            "[1, 2",
            "just a string",
            "other_node:\n  ros__parameters: {}\n",
            "ribbon_actuator: {}\n",
        ] {
            let mut p = ParamMap::defaults();
            let msg = p.load_str(text, "bad.yaml").unwrap_err().to_string();
            assert!(msg.starts_with("bad.yaml"), "{text}: {msg}");
        }
    }
}
