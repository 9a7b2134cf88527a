//! Shared helpers of the integration tests.
#![allow(dead_code)]

use ribbon_actuator::config::{RibbonStretchForm, SimConfig};
use ribbon_actuator::rod::energy::Level;
use ribbon_actuator::rod::{RodModel, RodState};
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, SweepResult, sweep};

// The helpers the examples share with tests/work.rs; `config_file` from there.
#[path = "../../examples/common/work.rs"]
mod work;
// (Unused by some tests, like the rest of this module: `dead_code` above.)
#[allow(unused_imports)]
pub use work::config_file;

/// The default (narrow steel) configuration without the in-plane stretching term.
pub fn kirchhoff(f: impl FnOnce(&mut SimConfig)) -> SimConfig {
    let mut cfg = SimConfig::default_config();
    cfg.ribbon_stretch = RibbonStretchForm::Off;
    f(&mut cfg);
    cfg
}

/// Every generalized eigenpair `H v = lambda M v` of the free DOFs at `st` (dense), the lowest
/// first, each `v` M-normalised.
pub fn generalized_modes(s: &mut Solver, st: &mut RodState) -> Vec<(f64, Vec<f64>)> {
    s.evaluate(st, Level::Hessian);
    let free = s.model.free_range();
    let m = s.mass_free().to_vec();
    let nf = free.len();
    let h = nalgebra::DMatrix::from_fn(nf, nf, |i, j| {
        s.eval.hess.get(free.start + i, free.start + j) / (m[i] * m[j]).sqrt()
    });
    let eig = h.symmetric_eigen();
    let mut modes: Vec<(f64, Vec<f64>)> = (0..nf)
        .map(|k| {
            let v = (0..nf).map(|i| eig.eigenvectors[(i, k)] / m[i].sqrt()).collect();
            (eig.eigenvalues[k], v)
        })
        .collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    modes
}

/// A solver for a configuration.
pub fn solver(cfg: &SimConfig) -> Solver {
    Solver::new(RodModel::new(cfg).expect("valid configuration"), cfg.solver)
}

/// The paper's protocol from 0 to `to_deg`.
pub fn run_sweep(cfg: &SimConfig, to_deg: f64) -> SweepResult {
    let mut s = solver(cfg);
    let opts = SweepOptions {
        to: to_deg.to_radians(),
        ..SweepOptions::default()
    };
    sweep(&mut s, opts, |_| {}).expect("sweep succeeds")
}

/// `-p name:=value` for each parameter.
fn param_args(params: &[&str]) -> Vec<String> {
    params.iter().flat_map(|p| ["-p".to_string(), p.to_string()]).collect()
}

/// The node binary on ROS `domain` with the ROS arguments `ros_args` (after `--ros-args`),
/// loopback only; killed (SIGKILL) when dropped, also on a panic.
pub struct NodeProcess(std::process::Child);

impl NodeProcess {
    /// The node binary with the ROS arguments `ros_args`, its standard error into `log` if
    /// given (else inherited).
    fn launch(domain: u16, ros_args: &[String], log: Option<&std::path::Path>) -> Self {
        let stderr = log.map(|log| std::fs::File::create(log).expect("the log file").into());
        Self::launch_with(domain, ros_args, stderr)
    }

    /// The node binary with the ROS arguments `ros_args`, its standard error `stderr` if
    /// given (else inherited).
    fn launch_with(domain: u16, ros_args: &[String], stderr: Option<std::process::Stdio>) -> Self {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_ribbon_actuator"));
        command
            .arg("--ros-args")
            .args(ros_args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
        if let Some(stderr) = stderr {
            command.stderr(stderr);
        }
        NodeProcess(command.spawn().expect("the node starts"))
    }

    /// Starts the node with parameters `name:=value`, its standard error a pipe whose reading
    /// end is closed at once (the launcher that read it gone): every line it writes fails.
    #[allow(dead_code)]
    pub fn start_with_closed_stderr(domain: u16, params: &[&str]) -> Self {
        let mut node = Self::launch_with(domain, &param_args(params), Some(std::process::Stdio::piped()));
        drop(node.0.stderr.take());
        node
    }

    /// Starts the node with parameters `name:=value` and its standard error `stderr`.
    pub fn start_with_stderr(domain: u16, params: &[&str], stderr: std::process::Stdio) -> Self {
        Self::launch_with(domain, &param_args(params), Some(stderr))
    }

    /// A node the caller started itself (with settings of its own, such as limits).
    #[allow(dead_code)]
    pub fn from_child(child: std::process::Child) -> Self {
        NodeProcess(child)
    }

    /// Whether the node is still running.
    #[allow(dead_code)]
    pub fn running(&mut self) -> bool {
        self.0.try_wait().expect("the node's status").is_none()
    }

    /// Starts the node with `ros_args`.
    pub fn spawn(domain: u16, ros_args: &[String]) -> Self {
        Self::launch(domain, ros_args, None)
    }

    /// Starts the node with parameters `name:=value`.
    pub fn start(domain: u16, params: &[&str]) -> Self {
        Self::spawn(domain, &param_args(params))
    }

    /// Starts the node with parameters `name:=value`, its standard error into `log`.
    pub fn start_logged(domain: u16, params: &[&str], log: &std::path::Path) -> Self {
        Self::launch(domain, &param_args(params), Some(log))
    }

    /// Starts the node with the ROS arguments `ros_args`, its standard error into `log`.
    pub fn spawn_logged(domain: u16, ros_args: &[String], log: &std::path::Path) -> Self {
        Self::launch(domain, ros_args, Some(log))
    }

    /// Starts the node under the name `name`.
    pub fn named(domain: u16, name: &str) -> Self {
        Self::spawn(domain, &["-r".into(), format!("__node:={name}")])
    }

    /// SIGINT, as Ctrl-C: the node shuts down cleanly (and finishes its recording). Its exit
    /// status, within 30 s.
    pub fn interrupt(&mut self) -> std::process::ExitStatus {
        self.signal("INT")
    }

    /// SIGTERM, as `kill`, `docker stop` or systemd send: the same clean shutdown. Its exit
    /// status, within 30 s.
    pub fn terminate(&mut self) -> std::process::ExitStatus {
        self.signal("TERM")
    }

    fn signal(&mut self, name: &str) -> std::process::ExitStatus {
        let pid = self.0.id().to_string();
        let sent = std::process::Command::new("kill")
            .args([&format!("-{name}"), &pid])
            .status();
        assert!(sent.is_ok_and(|s| s.success()), "kill -{name} {pid}");
        for _ in 0..3000 {
            if let Some(status) = self.0.try_wait().expect("the node's status") {
                return status;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        panic!("the node did not exit within 30 s of SIG{name}");
    }

    /// SIGKILL: the node leaves its resources behind, as a crash would.
    pub fn crash(mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A test's own tokio runtime (two workers).
pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

/// A controller participant on `domain`, loopback only: a ros2-client node of its own, as an
/// external controller would be.
pub fn controller(domain: u16) -> ros2_client::Node {
    let ctx = ribbon_actuator::ros::context(domain, true).unwrap();
    ctx.new_node(
        ros2_client::NodeName::new("/", "test_controller").unwrap(),
        ros2_client::NodeOptions::new(),
    )
    .unwrap()
}

/// A client of the service `ns`/`name` of type `pkg`/`ty`, with the default profile.
pub fn client<Req, Resp>(
    c: &mut ros2_client::Node,
    ns: &str,
    name: &str,
    pkg: &str,
    ty: &str,
) -> ros2_client::Client<Req, Resp>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + Clone + 'static,
{
    c.create_client::<Req, Resp>(
        ros2_client::ServiceMapping::Enhanced,
        &ros2_client::Name::new(ns, name).unwrap(),
        &ros2_client::ServiceTypeName::new(pkg, ty),
        ribbon_actuator::ros::default_qos(),
        ribbon_actuator::ros::default_qos(),
    )
    .unwrap()
}

/// Calls a service with a 5 s timeout per try, up to 6 tries (a client whose service just
/// appeared can wait seconds for its first reply).
pub async fn call<Req, Resp>(client: &ros2_client::Client<Req, Resp>, request: Req) -> Resp
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    for _ in 0..6 {
        let Ok(id) = client.async_send_request(request.clone()).await else {
            tokio::time::sleep(std::time::Duration::from_millis(200)).await;
            continue;
        };
        if let Ok(Ok(r)) =
            tokio::time::timeout(std::time::Duration::from_secs(5), client.async_receive_response(id)).await
        {
            return r;
        }
    }
    panic!("no reply");
}

/// A topic `ns`/`name` of type `pkg`/`ty` with the profile `q`.
pub fn topic(
    c: &ros2_client::Node,
    ns: &str,
    name: &str,
    pkg: &str,
    ty: &str,
    q: &ros2_client::QosProfile,
) -> ros2_client::dds::rustdds::Topic {
    ribbon_actuator::ros::topic(c, ns, name, pkg, ty, q).unwrap()
}

/// A subscription of `c` to the topic `ns`/`name` of type `pkg`/`ty` with the profile `q`.
pub fn subscribe<M: ros2_client::Message + 'static>(
    c: &mut ros2_client::Node,
    ns: &str,
    name: &str,
    pkg: &str,
    ty: &str,
    q: &ros2_client::QosProfile,
) -> ros2_client::Subscription<M> {
    let t = topic(c, ns, name, pkg, ty, q);
    c.create_subscription::<M>(&t, None).unwrap()
}

/// Waits until `publisher` has a matched subscription (the node's reader), within 30 s. The
/// controller `node` must be spinning (its spinner keeps the counts).
pub async fn matched<M: ros2_client::Message>(publisher: &ros2_client::Publisher<M>, node: &ros2_client::Node) {
    for _ in 0..3000 {
        if publisher.get_subscription_count(node) > 0 {
            return;
        }
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
    panic!("no subscription matched the publisher in 30 s");
}

/// `ribbon-sim replay FILE --check --json`: its exit code, JSON and standard error.
pub fn replay_check(file: &std::path::Path) -> (i32, serde_json::Value, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ribbon-sim"))
        .args(["replay", file.to_str().unwrap(), "--check", "--json"])
        .output()
        .expect("ribbon-sim runs");
    let json = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    (
        out.status.code().unwrap_or(-1),
        json,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
