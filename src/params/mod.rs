//! Parameters, the ROS edge of the configuration: the declared table (`schema.rs`), ROS 2
//! parameter files and `KEY=VALUE` overrides (`yaml.rs`), and the validated
//! [`crate::config::SimConfig`] built from them (`build.rs`). The core reads only
//! [`crate::config`].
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
//! type and range when the [`crate::config::SimConfig`] is built.

mod build;
mod schema;
mod yaml;

pub use schema::{
    BENDING_STIFFNESSES, CLOCK_MODES, INTEGRATORS, PARAMETERS, ParamKind, ParamSpec, RIBBON_STRETCH_FORMS, spec,
};

use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::fmt;
use thiserror::Error;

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
            let value = yaml::scalar(&yaml_rust2::YamlLoader::load_from_str(p.default).expect("default")[0])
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

    /// The value of `key`, if set.
    pub fn value(&self, key: &str) -> Option<&ParamValue> {
        self.values.get(key).map(|(v, _)| v)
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

pub(crate) fn unknown(origin: &str, key: &str) -> ConfigError {
    ConfigError::Unknown {
        origin: origin.into(),
        key: key.into(),
        known: PARAMETERS.iter().map(|p| p.name).collect::<Vec<_>>().join(", "),
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, RibbonStretchForm, SimConfig};
    use crate::ribbon::Ribbon;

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
