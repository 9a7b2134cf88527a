//! What the benchmark examples share: starting the node binary beside them.

/// Starts the release build's `ribbon_actuator` (next to this example's binary) on ROS
/// `domain`, loopback only, with `ros_args` after `--ros-args` and its log discarded.
#[allow(dead_code)]
pub fn spawn_node(domain: u16, ros_args: &[&str]) -> std::process::Child {
    spawn_node_with(domain, ros_args, None)
}

/// [`spawn_node`], secured with `keystore` (enclave `/ribbon_actuator`) when one is given.
#[allow(dead_code)]
pub fn spawn_node_with(domain: u16, ros_args: &[&str], keystore: Option<&std::path::Path>) -> std::process::Child {
    let exe = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("ribbon_actuator");
    let mut node = std::process::Command::new(&exe);
    node.arg("--ros-args").args(ros_args);
    if let Some(keystore) = keystore {
        node.args(["--enclave", "/ribbon_actuator"]);
        secure(&mut node, keystore);
    }
    node.env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e} (build it first: cargo build --release)", exe.display()))
}

/// The keystore of `RIBBON_BENCH_KEYSTORE` (one that `config/security/make-keystore` made), if
/// set: a benchmark then runs its nodes and its own participant under DDS Security, for the
/// cost of security against a run without.
#[allow(dead_code)] // Not every benchmark runs secured.
pub fn keystore() -> Option<std::path::PathBuf> {
    std::env::var_os("RIBBON_BENCH_KEYSTORE").map(std::path::PathBuf::from)
}

/// Makes `node` (a command starting the node binary, whose ROS arguments name the enclave
/// `/ribbon_actuator`) run secured with `keystore`, Enforce, as SROS2's variables say.
#[allow(dead_code)]
pub fn secure(node: &mut std::process::Command, keystore: &std::path::Path) {
    node.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", keystore);
}
