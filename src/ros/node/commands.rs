//! Where a stage command enters: the three command topics and the `reset` service. Commands
//! are checked here (a wrong length or a non-finite value is refused and logged at most once
//! a second) and handed, as they arrived, to the simulation thread, which folds each control
//! period's commands onto its setpoints ([`fold`]: latest wins) and counts the refused.

use super::Warner;
use super::sim_thread::Link;
use crate::Real;
use crate::ros::msg;
use futures::StreamExt;
use ros2_client::{Server, Subscription};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How long a `reset` call waits for the simulation thread to answer (a reset builds the
/// base state: well under a second at N = 200).
const RESET_TIMEOUT: Duration = Duration::from_secs(10);

/// The setpoints of a `commands` message, or why it is refused.
pub fn check_pair(data: &[Real]) -> Result<[Real; 2], String> {
    if data.len() != 2 {
        Err(format!(
            "commands: expected 2 values [phi_left, phi_right], got {}",
            data.len()
        ))
    } else if !data.iter().all(|x| x.is_finite()) {
        Err(format!("commands: non-finite value in {data:?}"))
    } else {
        Ok([data[0], data[1]])
    }
}

/// The setpoint of a `<side>_stage/command` message, or why it is refused.
pub fn check_stage(index: usize, value: Real) -> Result<Real, String> {
    let which = if index == 0 { "left" } else { "right" };
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!("{which}_stage/command: non-finite value {value}"))
    }
}

/// A stage command as it arrived, kept for the simulation thread (which applies it, and
/// records it when the node records).
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// On `commands`: the values as received ([phi_left, phi_right] when good).
    Pair(Vec<Real>),
    /// On `<side>_stage/command`: the stage (0 left, 1 right) and the value.
    Stage(usize, Real),
}

impl Command {
    /// Why the command is refused, if it is.
    pub fn refusal(&self) -> Option<String> {
        match self {
            Command::Pair(data) => check_pair(data).err(),
            Command::Stage(index, value) => check_stage(*index, *value).err(),
        }
    }
}

/// The setpoints after `commands`, applied in order onto `base` (latest wins; a stage
/// command keeps the other stage's setpoint), if any was good; and how many were refused.
/// The simulation thread folds each control period's commands onto the setpoints it holds,
/// so the outcome depends on the commands and their order only, never on when a message
/// arrived relative to a control period's work (a recording replays it exactly).
pub fn fold(base: [Real; 2], commands: &[Command]) -> (Option<[Real; 2]>, u64) {
    let mut setpoint = None;
    let mut refused = 0;
    for c in commands {
        let mut sp = setpoint.unwrap_or(base);
        let good = match c {
            Command::Pair(data) => check_pair(data).map(|v| sp = v).is_ok(),
            Command::Stage(index, value) => check_stage(*index, *value).map(|v| sp[*index] = v).is_ok(),
        };
        if good {
            setpoint = Some(sp);
        } else {
            refused += 1;
        }
    }
    (setpoint, refused)
}

/// Hands each command to the simulation thread as it arrives (a refused one too: it counts
/// there, in the period that takes it) and wakes it; logs refusals at most once a second.
#[derive(Clone)]
pub struct Inbox {
    link: Arc<Link>,
    warner: Arc<Mutex<Warner>>,
}

impl Inbox {
    /// The inbox of the simulation on `link`.
    pub fn new(link: Arc<Link>) -> Self {
        Self {
            link,
            warner: Arc::new(Mutex::new(Warner::default())),
        }
    }

    /// Passes `command` on, and says why it is refused if it is.
    fn accept(&self, command: Command) {
        let refusal = command.refusal();
        self.link.lock().commands.push(command);
        self.link.wake();
        if let Some(why) = refusal {
            self.warner.lock().unwrap_or_else(|e| e.into_inner()).warn(&why);
        }
    }

    /// Serves the `commands` topic ([phi_left, phi_right], rad).
    pub async fn pairs(self, sub: Subscription<msg::Float64MultiArray>) {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(r) = stream.next().await {
            let Ok((m, _)) = r else { continue };
            self.accept(Command::Pair(m.data));
        }
    }

    /// Serves one stage's command topic (stage `index`: 0 left, 1 right; rad).
    pub async fn stage(self, sub: Subscription<msg::Float64>, index: usize) {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(r) = stream.next().await {
            let Ok((m, _)) = r else { continue };
            self.accept(Command::Stage(index, m.data));
        }
    }
}

/// Serves `reset` (std_srvs/Trigger): the simulation thread resets at its next control
/// period and answers whether it could.
pub async fn reset(link: Arc<Link>, server: Server<msg::TriggerRequest, msg::TriggerResponse>) {
    let mut requests = Box::pin(server.receive_request_stream());
    while let Some(r) = requests.next().await {
        let Ok((id, _)) = r else { continue };
        let (tx, rx) = std::sync::mpsc::channel();
        link.lock().reset.push(tx);
        link.wake();
        let reply = tokio::task::spawn_blocking(move || rx.recv_timeout(RESET_TIMEOUT))
            .await
            .ok()
            .and_then(|r| r.ok())
            .unwrap_or(msg::TriggerResponse {
                success: false,
                message: "the simulation did not answer".into(),
            });
        let _ = server.async_send_response(id, reply).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_s_commands_fold_in_order_onto_the_setpoints() {
        let base = [0.1, 0.2];
        assert_eq!(fold(base, &[]), (None, 0));
        // A stage command keeps the other stage's setpoint; the latest wins.
        let c = [Command::Stage(0, 1.0), Command::Stage(1, 2.0), Command::Stage(0, 3.0)];
        assert_eq!(fold(base, &c), (Some([3.0, 2.0]), 0));
        // A pair replaces both; a stage command after it keeps the pair's other value.
        let c = [
            Command::Stage(1, 9.0),
            Command::Pair(vec![4.0, 5.0]),
            Command::Stage(0, 6.0),
        ];
        assert_eq!(fold(base, &c), (Some([6.0, 5.0]), 0));
        // Refused ones are counted and change nothing.
        let c = [
            Command::Pair(vec![1.0]),
            Command::Stage(1, f64::NAN),
            Command::Pair(vec![f64::INFINITY, 0.0]),
        ];
        assert_eq!(fold(base, &c), (None, 3));
        let c = [Command::Stage(0, 7.0), Command::Pair(vec![1.0, 2.0, 3.0])];
        assert_eq!(fold(base, &c), (Some([7.0, 0.2]), 1));
    }
}
