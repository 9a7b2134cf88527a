//! ROS 2 parameter files and `KEY=VALUE` overrides: YAML read into a [`ParamMap`], nested
//! maps flattened to dotted names, every key checked against the declared table.

use super::{ConfigError, NODE_NAME, ParamMap, ParamValue, spec, unknown};
use yaml_rust2::{Yaml, YamlLoader};

impl ParamMap {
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
        let value = scalar(doc).ok_or_else(|| invalid("a number, string, bool or list".into()))?;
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
                let value = scalar(yaml).ok_or_else(|| ConfigError::Invalid {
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

pub(super) fn scalar(y: &Yaml) -> Option<ParamValue> {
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
