//! Where a stage command enters: the three command topics and the `reset` service. Commands
//! are checked here (a wrong length or a non-finite value is refused, counted and logged at
//! most once a second) and the accepted ones become the latest-wins setpoint of the
//! simulation thread.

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

/// Applies checked commands to the shared setpoint (latest wins, a single-stage command
/// keeps the other stage's setpoint) and wakes the simulation; counts and logs refusals.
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

    /// Applies `update` to the current setpoints if `checked` is good.
    fn accept<T>(&self, checked: Result<T, String>, update: impl FnOnce(&mut [Real; 2], T)) {
        let mut s = self.link.lock();
        match checked {
            Ok(value) => {
                let mut sp = s
                    .setpoint
                    .or(s.snapshot.as_ref().map(|x| x.view.setpoint))
                    .unwrap_or([0.0; 2]);
                update(&mut sp, value);
                s.setpoint = Some(sp);
                drop(s);
                self.link.wake();
            }
            Err(why) => {
                s.rejected += 1;
                drop(s);
                self.warner.lock().unwrap_or_else(|e| e.into_inner()).warn(&why);
            }
        }
    }

    /// Serves the `commands` topic ([phi_left, phi_right], rad).
    pub async fn pairs(self, sub: Subscription<msg::Float64MultiArray>) {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(r) = stream.next().await {
            let Ok((m, _)) = r else { continue };
            self.accept(check_pair(&m.data), |sp, v| *sp = v);
        }
    }

    /// Serves one stage's command topic (stage `index`: 0 left, 1 right; rad).
    pub async fn stage(self, sub: Subscription<msg::Float64>, index: usize) {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(r) = stream.next().await {
            let Ok((m, _)) = r else { continue };
            self.accept(check_stage(index, m.data), |sp, v| sp[index] = v);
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
