//! What the benchmark examples share: starting the node binary beside them.

/// Starts the release build's `ribbon_actuator` (next to this example's binary) on ROS
/// `domain`, loopback only, with `ros_args` after `--ros-args` and its log discarded.
pub fn spawn_node(domain: u16, ros_args: &[&str]) -> std::process::Child {
    let exe = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("ribbon_actuator");
    std::process::Command::new(&exe)
        .arg("--ros-args")
        .args(ros_args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e} (build it first: cargo build --release)", exe.display()))
}
