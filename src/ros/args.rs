//! The usual ROS 2 command-line arguments: `--ros-args --params-file FILE -p name:=value
//! -r __ns:=/ns -r __node:=name`, and the environment (`ROS_DOMAIN_ID`,
//! `ROS_AUTOMATIC_DISCOVERY_RANGE`).

use crate::params::{ConfigError, NODE_NAME, ParamMap};
use std::path::PathBuf;

/// What the command line says.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// `--params-file` files, in order.
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value` assignments, in order.
    pub params: Vec<(String, String)>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
}

impl RosArgs {
    /// Parses `args` (without the program name). Only what follows `--ros-args` (up to a
    /// lone `--`) is read; anything else there is an error naming it.
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let mut out = RosArgs::default();
        let mut it = args.iter();
        let mut in_ros = false;
        while let Some(a) = it.next() {
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    return Err(format!("unexpected argument '{a}' (ROS arguments follow --ros-args)"));
                }
                continue;
            }
            let mut value = |flag: &str| it.next().cloned().ok_or(format!("{flag} needs a value"));
            match a.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "--params-file" => out.params_files.push(PathBuf::from(value(a)?)),
                "-p" | "--param" => {
                    let v = value(a)?;
                    let (name, val) = v.split_once(":=").ok_or(format!("{a} {v}: expected name:=value"))?;
                    out.params.push((name.to_string(), val.to_string()));
                }
                "-r" | "--remap" => {
                    let v = value(a)?;
                    match v.split_once(":=") {
                        Some(("__ns", ns)) => out.namespace = Some(ns.to_string()),
                        Some(("__node", n)) | Some(("__name", n)) => out.node_name = Some(n.to_string()),
                        _ => {
                            return Err(format!(
                                "{a} {v}: only __ns:=... and __node:=... remappings are supported"
                            ));
                        }
                    }
                }
                "--log-level" => {
                    value(a)?;
                }
                other => return Err(format!("unsupported ROS argument '{other}'")),
            }
        }
        if let Some(ns) = &out.namespace
            && !ns.starts_with('/')
        {
            return Err(format!("-r __ns:={ns}: a namespace must start with '/'"));
        }
        Ok(out)
    }

    /// The node name.
    pub fn name(&self) -> &str {
        self.node_name.as_deref().unwrap_or(NODE_NAME)
    }

    /// The namespace ("/" by default).
    pub fn namespace(&self) -> &str {
        self.namespace.as_deref().unwrap_or("/")
    }

    /// The parameters: declared defaults, then the files, then `-p` overrides.
    pub fn parameters(&self) -> Result<ParamMap, ConfigError> {
        let mut map = ParamMap::defaults();
        for f in &self.params_files {
            map.load_file_for(f, self.name())?;
        }
        for (name, value) in &self.params {
            map.set_from_str(&format!("{name}={value}"), "-p")?;
        }
        Ok(map)
    }
}

/// `ROS_DOMAIN_ID` (default 0), checked to be in 0..=232.
pub fn domain_id() -> Result<u16, String> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => match s.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => Err(format!("ROS_DOMAIN_ID = {s:?}: must be an integer in [0, 232]")),
        },
    }
}

/// Whether discovery is restricted to this host (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`).
pub fn localhost_only() -> bool {
    std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").is_ok_and(|v| v.eq_ignore_ascii_case("LOCALHOST"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn parses_the_usual_arguments() {
        let a = RosArgs::parse(&args(
            "--ros-args --params-file config/wide.yaml -p model.segments:=30 -r __ns:=/lab -r __node:=act1",
        ))
        .unwrap();
        assert_eq!(a.params_files, vec![PathBuf::from("config/wide.yaml")]);
        assert_eq!(a.params, vec![("model.segments".into(), "30".into())]);
        assert_eq!((a.namespace(), a.name()), ("/lab", "act1"));
        assert_eq!(RosArgs::parse(&[]).unwrap(), RosArgs::default());
    }

    #[test]
    fn refuses_what_it_does_not_support() {
        for bad in [
            "extra",
            "--ros-args -r chatter:=talk",
            "--ros-args -p model.segments",
            "--ros-args -r __ns:=lab",
            "--ros-args --enclave x",
            "--ros-args --params-file",
        ] {
            assert!(RosArgs::parse(&args(bad)).is_err(), "{bad}");
        }
    }
}
