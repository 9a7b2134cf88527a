//! The usual ROS 2 command-line arguments: `--ros-args --params-file FILE -p name:=value
//! -r __ns:=/ns -r __node:=name --enclave /name`, and the environment (`ROS_DOMAIN_ID`,
//! `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_STATIC_PEERS`, `ROS_SECURITY_*`).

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
    /// `--enclave PATH` (`-e PATH`): the security enclave.
    pub enclave: Option<String>,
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
                "-e" | "--enclave" => {
                    let v = value(a)?;
                    if !v.starts_with('/') {
                        return Err(format!("{a} {v}: an enclave is an absolute path (/name)"));
                    }
                    out.enclave = Some(v);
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

/// SROS2's strategy when security is on but an enclave's files are missing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SecurityStrategy {
    /// Refuse to start.
    Enforce,
    /// Warn and run without security.
    Permissive,
}

/// The files of the enclave a participant uses, under their SROS2 names.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// The security settings as SROS2 names them: `ROS_SECURITY_ENABLE` (`true` turns security
/// on; anything else, or unset, leaves it off and nothing changes), `ROS_SECURITY_STRATEGY`
/// (`Enforce` or `Permissive`, the default), `ROS_SECURITY_KEYSTORE` (the keystore folder)
/// and the enclave (`ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--enclave`, else `/`). Returns
/// the enclave's folder (`<keystore>/enclaves/<enclave>`) with its files present and passing
/// `check` (the node's is `enclave::check`, a look at the documents that names what is
/// wrong), none when security is off or a Permissive start goes without it, and what to tell
/// the user; an error when an Enforce start cannot be secured.
pub fn security(
    env: impl Fn(&str) -> Option<String>,
    enclave_arg: Option<&str>,
    check: impl Fn(&std::path::Path) -> Result<(), String>,
) -> Result<(Option<PathBuf>, Vec<String>), String> {
    let on = env("ROS_SECURITY_ENABLE").is_some_and(|v| v.trim().eq_ignore_ascii_case("true"));
    if !on {
        return Ok((None, Vec::new()));
    }
    let strategy = match env("ROS_SECURITY_STRATEGY").as_deref().map(str::trim) {
        None | Some("") => SecurityStrategy::Permissive,
        Some(s) if s.eq_ignore_ascii_case("Enforce") => SecurityStrategy::Enforce,
        Some(s) if s.eq_ignore_ascii_case("Permissive") => SecurityStrategy::Permissive,
        Some(s) => return Err(format!("ROS_SECURITY_STRATEGY = {s:?}: expected Enforce or Permissive")),
    };
    let enclave = env("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .filter(|e| !e.trim().is_empty())
        .or(enclave_arg.map(str::to_string))
        .unwrap_or_else(|| "/".into());
    let problem = match env("ROS_SECURITY_KEYSTORE").filter(|k| !k.trim().is_empty()) {
        None => Err("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set".to_string()),
        Some(keystore) => {
            let dir = PathBuf::from(&keystore)
                .join("enclaves")
                .join(enclave.trim_start_matches('/'));
            match ENCLAVE_FILES.iter().map(|f| dir.join(f)).find(|f| !f.is_file()) {
                Some(missing) => Err(format!(
                    "the enclave {enclave} of the keystore {keystore} lacks {}",
                    missing.display()
                )),
                None => check(&dir)
                    .map(|()| dir)
                    .map_err(|e| format!("the enclave {enclave} of the keystore {keystore}: {e}")),
            }
        }
    };
    match (problem, strategy) {
        (Ok(dir), _) => Ok((Some(dir), Vec::new())),
        (Err(e), SecurityStrategy::Enforce) => {
            Err(format!("{e}; ROS_SECURITY_STRATEGY=Enforce: not starting unsecured"))
        }
        (Err(e), SecurityStrategy::Permissive) => Ok((
            None,
            vec![format!(
                "{e}; ROS_SECURITY_STRATEGY=Permissive: running WITHOUT security"
            )],
        )),
    }
}

/// How far the node discovers peers, from `ROS_AUTOMATIC_DISCOVERY_RANGE` and
/// `ROS_STATIC_PEERS` as ROS 2 names them: whether to restrict RustDDS to 127.0.0.1, and what
/// to tell the user about settings RustDDS cannot honour. Unset or empty is ROS 2's default,
/// `SUBNET`: multicast discovery on every interface (all hosts of the local networks on the
/// same `ROS_DOMAIN_ID`). An unknown value is refused (falling back to `SUBNET` would send
/// where the user meant not to).
pub fn discovery(range: Option<&str>, static_peers: Option<&str>) -> Result<(bool, Vec<String>), String> {
    let mut notes = Vec::new();
    let localhost = match range.map(str::trim).unwrap_or("") {
        "" => false,
        r if r.eq_ignore_ascii_case("LOCALHOST") => true,
        r if r.eq_ignore_ascii_case("SUBNET") || r.eq_ignore_ascii_case("SYSTEM_DEFAULT") => false,
        r if r.eq_ignore_ascii_case("OFF") => {
            notes.push(
                "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS cannot switch discovery off; restricted to 127.0.0.1 instead (nothing leaves this host)".into(),
            );
            true
        }
        r => {
            return Err(format!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE = {r:?}: expected LOCALHOST, SUBNET, SYSTEM_DEFAULT or OFF"
            ));
        }
    };
    if static_peers.is_some_and(|p| !p.trim().is_empty()) {
        notes.push(
            "ROS_STATIC_PEERS is ignored: RustDDS 0.15 has no list of initial peers; peers are discovered by multicast on the interfaces of the discovery range (docs/node.md, \"Several hosts\")".into(),
        );
    }
    Ok((localhost, notes))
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
        let e = RosArgs::parse(&args("--ros-args --enclave /ribbon_actuator")).unwrap();
        assert_eq!(e.enclave.as_deref(), Some("/ribbon_actuator"));
    }

    #[test]
    fn security_as_sros2_names_it() {
        // The documents' check passes here (the files are empty); `failing_checks` fails it.
        fn sec(
            env: impl Fn(&str) -> Option<String>,
            enclave: Option<&str>,
        ) -> Result<(Option<PathBuf>, Vec<String>), String> {
            security(env, enclave, |_| Ok(()))
        }
        let dir = std::env::temp_dir().join(format!("ribbon-args-ks-{}", std::process::id()));
        let enclave = dir.join("enclaves").join("ribbon_actuator");
        std::fs::create_dir_all(&enclave).unwrap();
        let ks = dir.to_str().unwrap().to_string();
        let env = |pairs: &'static [(&'static str, &'static str)], ks: String| {
            move |k: &str| {
                if k == "ROS_SECURITY_KEYSTORE" {
                    return Some(ks.clone());
                }
                pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
            }
        };
        // Off unless ROS_SECURITY_ENABLE=true: nothing changes.
        assert_eq!(sec(env(&[], ks.clone()), None), Ok((None, vec![])));
        assert_eq!(
            sec(env(&[("ROS_SECURITY_ENABLE", "1")], ks.clone()), None),
            Ok((None, vec![]))
        );
        // Files missing: Enforce refuses naming the file, Permissive warns and goes on.
        let enforce = &[("ROS_SECURITY_ENABLE", "true"), ("ROS_SECURITY_STRATEGY", "Enforce")];
        let e = sec(env(enforce, ks.clone()), Some("/ribbon_actuator")).unwrap_err();
        assert!(
            e.contains("identity_ca.cert.pem") && e.contains("not starting unsecured"),
            "{e}"
        );
        let (none, notes) = sec(
            env(&[("ROS_SECURITY_ENABLE", "true")], ks.clone()),
            Some("/ribbon_actuator"),
        )
        .unwrap();
        assert!(none.is_none() && notes[0].contains("WITHOUT security"), "{notes:?}");
        // With the files: the enclave's folder; the override wins over --enclave.
        for f in ENCLAVE_FILES {
            std::fs::write(enclave.join(f), "").unwrap();
        }
        let (found, _) = sec(env(enforce, ks.clone()), Some("/ribbon_actuator")).unwrap();
        assert_eq!(found, Some(enclave.clone()));
        let over = &[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/ribbon_actuator"),
        ];
        assert_eq!(sec(env(over, ks.clone()), Some("/elsewhere")).unwrap().0, Some(enclave));
        assert!(
            sec(
                env(
                    &[("ROS_SECURITY_ENABLE", "true"), ("ROS_SECURITY_STRATEGY", "Lax")],
                    ks.clone()
                ),
                None
            )
            .is_err()
        );
        // A document the check finds wrong: Enforce refuses with its reason, Permissive
        // warns with it and goes on without security.
        let bad = |_: &std::path::Path| Err("permissions.p7s: its signature does not verify".to_string());
        let e = security(env(enforce, ks.clone()), Some("/ribbon_actuator"), bad).unwrap_err();
        assert!(
            e.contains("/ribbon_actuator")
                && e.contains("permissions.p7s: its signature")
                && e.contains("not starting unsecured"),
            "{e}"
        );
        let permissive = &[("ROS_SECURITY_ENABLE", "true"), ("ROS_SECURITY_STRATEGY", "Permissive")];
        let (none, notes) = security(env(permissive, ks.clone()), Some("/ribbon_actuator"), bad).unwrap();
        assert!(
            none.is_none() && notes[0].contains("permissions.p7s") && notes[0].contains("WITHOUT security"),
            "{notes:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_discovery_range_as_ros_2_names_it() {
        assert_eq!(discovery(None, None), Ok((false, vec![])));
        assert_eq!(discovery(Some("localhost"), None), Ok((true, vec![])));
        assert_eq!(discovery(Some("SUBNET"), None), Ok((false, vec![])));
        assert_eq!(discovery(Some("SYSTEM_DEFAULT"), None), Ok((false, vec![])));
        let (off, notes) = discovery(Some("OFF"), None).unwrap();
        assert!(off && notes[0].contains("127.0.0.1"), "{notes:?}");
        let (_, notes) = discovery(Some("SUBNET"), Some("10.0.0.2")).unwrap();
        assert!(notes[0].contains("ROS_STATIC_PEERS is ignored"), "{notes:?}");
        assert!(discovery(Some("LAN"), None).unwrap_err().contains("expected LOCALHOST"));
    }

    #[test]
    fn refuses_what_it_does_not_support() {
        for bad in [
            "extra",
            "--ros-args -r chatter:=talk",
            "--ros-args -p model.segments",
            "--ros-args -r __ns:=lab",
            "--ros-args --enclave x",
            "--ros-args --enclave",
            "--ros-args --params-file",
        ] {
            assert!(RosArgs::parse(&args(bad)).is_err(), "{bad}");
        }
    }
}
