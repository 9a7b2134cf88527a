//! `ribbon_actuator`: the ROS 2 node of the simulated twist actuator.
//!
//! `ribbon_actuator [--ros-args --params-file FILE -p name:=value -r __ns:=/ns -r __node:=name]`
//! Reads ROS_DOMAIN_ID; with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or OFF) it talks over
//! 127.0.0.1 only, with SUBNET (the default) on every interface. Ctrl-C (SIGINT) or SIGTERM
//! stops it cleanly.

use ribbon_actuator::ros::args::{RosArgs, discovery, domain_id, security};
use ribbon_actuator::ros::enclave;
use ribbon_actuator::ros::node::{NodeSettings, run};
use std::process::ExitCode;

fn main() -> ExitCode {
    // A file size limit (RLIMIT_FSIZE) that a recording reaches is a failed write, which the
    // recorder reports and rides out (the node goes on), not the signal that would kill the
    // node.
    // SAFETY: setting a signal's disposition to "ignore" touches no memory of this process.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let code = node();
    // The last lines (the shutdown's, the recording's) reach a reader that reads; a stderr
    // nobody reads does not hold the exit.
    ribbon_actuator::ros::log::flush(std::time::Duration::from_secs(2));
    code
}

fn node() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let ros = match RosArgs::parse(&args) {
        Ok(r) => r,
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: {e}");
            return ExitCode::from(2);
        }
    };
    let params = match ros.parameters() {
        Ok(p) => p,
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: {e}");
            return ExitCode::from(2);
        }
    };
    let domain = match domain_id() {
        Ok(d) => d,
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: {e}");
            return ExitCode::from(2);
        }
    };
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").ok();
    let peers = std::env::var("ROS_STATIC_PEERS").ok();
    let localhost_only = match discovery(range.as_deref(), peers.as_deref()) {
        Ok((localhost, notes)) => {
            for n in notes {
                ribbon_actuator::log_line!("ribbon_actuator: {n}");
            }
            localhost
        }
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: {e}");
            return ExitCode::from(2);
        }
    };
    let enclave = match security(|k| std::env::var(k).ok(), ros.enclave.as_deref(), enclave::check) {
        Ok((enclave, notes)) => {
            for n in notes {
                ribbon_actuator::log_line!("ribbon_actuator: {n}");
            }
            enclave
        }
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: {e}");
            return ExitCode::from(2);
        }
    };
    let settings = NodeSettings {
        name: ros.name().to_string(),
        namespace: ros.namespace().to_string(),
        domain,
        localhost_only,
        enclave,
        params,
    };
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    // SIGINT (Ctrl-C) and SIGTERM (what `kill`, `docker stop`, systemd and a launcher's
    // escalation send) both shut down cleanly: the recording finished, the iceoryx2
    // resources released. A handler that cannot be installed leaves that signal's default.
    let shutdown = async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        let terminated = async {
            match term.as_mut() {
                Some(t) => {
                    t.recv().await;
                }
                None => std::future::pending::<()>().await,
            }
        };
        let which = tokio::select! {
            _ = tokio::signal::ctrl_c() => "SIGINT",
            () = terminated => "SIGTERM",
        };
        ribbon_actuator::log_line!("ribbon_actuator: shutting down ({which})");
    };
    match runtime.block_on(run(settings, shutdown)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            ribbon_actuator::log_line!("ribbon_actuator: {e}");
            ExitCode::from(match e {
                ribbon_actuator::ros::node::NodeError::Config(_)
                | ribbon_actuator::ros::node::NodeError::Simulation(_) => 2,
                _ => 1,
            })
        }
    }
}
