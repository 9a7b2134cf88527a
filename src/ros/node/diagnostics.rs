//! `/diagnostics`: the node's health as a ROS 2 hardware driver reports it
//! (diagnostic_msgs/DiagnosticArray, once a second), one status per part, each OK, WARN or
//! ERROR by the thresholds below, with its figures as key-value pairs.
//!
//! | status (`<node>: ...`) | OK | WARN | ERROR |
//! |---|---|---|---|
//! | `real time` | real-time factor >= [`RTF_OK`] (`realtime` mode; always OK in `fast`) | >= [`RTF_WARN`] | below |
//! | `control period` | no period of the last second overran (was published after its end, [`super::sim_thread`]) | at most [`OVERRUN_WARN`] of them did | more |
//! | `snap onsets` | every onset of the last 10 s left the simulation within [`ONSET_LATE`] of the wall clock | within [`ONSET_WARN`] | later |
//! | `commands` | none refused or limited in the last 10 s | some | - |
//! | `tracking` | the followed equilibrium was not lost in the last 10 s | it was (found again from the motion) | - |
//! | `contact` | the ribbon does not touch itself | it does (the model does not resolve contact) | - |
//! | `security` | DDS Security on with its enclave, or not asked for | asked for (`ROS_SECURITY_ENABLE=true`) but running without it (Permissive) | - |
//! | `recording` | recording (`record.path`), or not asked for | - | stopped by a failed write (a full disk): the file holds what was flushed before |

use super::sim_thread::{HEALTH_HOLD, Health, Link, ONSET_LATE};
use crate::Real;
use crate::ros::msg::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::ros::record::{RecordStatus, Recorder};
use ros2_client::{Node, Publisher};
use std::time::Duration;

/// A real-time factor from which the `real time` status is OK: an idle loop wakes every 5 ms
/// and may then be up to that behind, by design, so a second's factor at rest can read 0.98.
pub const RTF_OK: Real = 0.98;
/// A real-time factor from which it is WARN rather than ERROR.
pub const RTF_WARN: Real = 0.9;
/// The share of a second's control periods that may overrun with the `control period`
/// status at WARN rather than ERROR.
pub const OVERRUN_WARN: Real = 0.01;
/// An onset lateness (s) up to which the `snap onsets` status is WARN rather than ERROR.
pub const ONSET_WARN: Real = 20e-3;

/// What the shell knows of the node besides its health.
#[derive(Debug, Clone, PartialEq)]
pub struct Identity {
    /// The node's fully qualified name (the statuses' prefix and hardware id).
    pub node: String,
    /// The security enclave in use, if any.
    pub enclave: Option<String>,
    /// Whether security was asked for.
    pub security_requested: bool,
    /// The recording's file, if the node records.
    pub record_path: Option<String>,
}

fn kv(key: &str, value: impl std::fmt::Display) -> KeyValue {
    KeyValue {
        key: key.into(),
        value: value.to_string(),
    }
}

/// The statuses of `health` and of the recording (`record`, if the node records).
pub fn statuses(id: &Identity, h: &Health, record: Option<&RecordStatus>) -> Vec<DiagnosticStatus> {
    let ms = |s: Real| format!("{:.3}", s * 1e3);
    let status = |part: &str, level: u8, message: String, values: Vec<KeyValue>| DiagnosticStatus {
        level,
        name: format!("{}: {part}", id.node),
        message,
        hardware_id: id.node.clone(),
        values,
    };
    let (ok, warn, error) = (DiagnosticStatus::OK, DiagnosticStatus::WARN, DiagnosticStatus::ERROR);
    let rtf_level = if !h.realtime || h.rtf >= RTF_OK {
        ok
    } else if h.rtf >= RTF_WARN {
        warn
    } else {
        error
    };
    let mode = if h.realtime { "realtime" } else { "fast" };
    let overrun_share = h.window_overruns as Real / h.window_periods.max(1) as Real;
    let period_level = if h.window_overruns == 0 {
        ok
    } else if overrun_share <= OVERRUN_WARN {
        warn
    } else {
        error
    };
    let onset_level = if h.worst_onset_lateness <= ONSET_LATE {
        ok
    } else if h.worst_onset_lateness <= ONSET_WARN {
        warn
    } else {
        error
    };
    let hold = HEALTH_HOLD.as_secs();
    vec![
        status(
            "real time",
            rtf_level,
            format!("{mode}: real-time factor {:.3} over the last second", h.rtf),
            vec![kv("clock mode", mode), kv("real-time factor", format!("{:.4}", h.rtf))],
        ),
        status(
            "control period",
            period_level,
            format!(
                "{} of {} control periods published after their end in the last second (work p99.9 {} ms, max {} ms; ahead of the wall clock by {} ms at least)",
                h.window_overruns,
                h.window_periods,
                ms(h.work[2]),
                ms(h.work[3]),
                ms(h.lead_min)
            ),
            vec![
                kv("periods in the last second", h.window_periods),
                kv("overruns in the last second", h.window_overruns),
                kv("overruns since the start", h.overruns),
                kv("overruns simulated after their end since the start", h.simulated_late),
                kv(
                    "overruns simulated in time and published late since the start",
                    h.overruns.saturating_sub(h.simulated_late),
                ),
                kv("periods since the start", h.periods),
                kv("work p50 [ms]", ms(h.work[0])),
                kv("work p99 [ms]", ms(h.work[1])),
                kv("work p99.9 [ms]", ms(h.work[2])),
                kv("work max [ms]", ms(h.work[3])),
                kv("least lead in the last second [ms]", ms(h.lead_min)),
                kv("lead allowed [ms]", ms(h.lead)),
                kv("periods taken back since the start", h.taken_back),
            ],
        ),
        status(
            "snap onsets",
            onset_level,
            match h.last_onset_lateness {
                Some(l) => format!(
                    "the latest onset left {} ms after its instant; the worst in the last {hold} s {} ms",
                    ms(l),
                    ms(h.worst_onset_lateness)
                ),
                None => "no snap yet".into(),
            },
            vec![
                kv("onsets", h.onsets),
                kv(&format!("late onsets (over {} ms)", ms(ONSET_LATE)), h.late_onsets),
                kv(
                    "latest onset lateness [ms]",
                    h.last_onset_lateness.map_or("-".into(), ms),
                ),
                kv(
                    &format!("worst onset lateness in the last {hold} s [ms]"),
                    ms(h.worst_onset_lateness),
                ),
            ],
        ),
        status(
            "commands",
            if h.recent_rejected { warn } else { ok },
            if h.recent_rejected {
                format!(
                    "commands refused or limited in the last {hold} s ({} so far)",
                    h.rejected
                )
            } else {
                format!("{} commands refused or limited so far", h.rejected)
            },
            vec![kv("rejected commands", h.rejected)],
        ),
        status(
            "tracking",
            if h.recent_tracking_failure { warn } else { ok },
            if h.recent_tracking_failure {
                format!(
                    "the followed equilibrium was lost without a fold in the last {hold} s and found again from the motion ({} since the last reset)",
                    h.tracking_failures
                )
            } else {
                format!("{} tracking failures since the last reset", h.tracking_failures)
            },
            vec![kv("tracking failures", h.tracking_failures)],
        ),
        status(
            "contact",
            if h.self_contact { warn } else { ok },
            if h.self_contact {
                "the ribbon touches itself: the model does not resolve contact, the motion is no longer physical".into()
            } else {
                "no self-contact".into()
            },
            vec![kv("self contact", h.self_contact)],
        ),
        match (&id.enclave, id.security_requested) {
            (Some(e), _) => status(
                "security",
                ok,
                format!("DDS Security on, enclave {e}"),
                vec![kv("security", "on"), kv("enclave", e)],
            ),
            (None, true) => status(
                "security",
                warn,
                "DDS Security was asked for but the node runs without it (Permissive)".into(),
                vec![kv("security", "off")],
            ),
            (None, false) => status("security", ok, "DDS Security off".into(), vec![kv("security", "off")]),
        },
        match (&id.record_path, record) {
            (Some(path), Some(r)) => match &r.stopped {
                Some(why) => status(
                    "recording",
                    error,
                    why.clone(),
                    vec![
                        kv("path", path),
                        kv("messages flushed", r.written),
                        kv("recording", "stopped"),
                    ],
                ),
                None => status(
                    "recording",
                    ok,
                    format!("recording to {path}"),
                    vec![
                        kv("path", path),
                        kv("messages flushed", r.written),
                        kv("recording", "on"),
                    ],
                ),
            },
            _ => status("recording", ok, "not recording".into(), vec![kv("recording", "off")]),
        },
    ]
}

/// Publishes the statuses once a second, stamped on the node's clock at the simulation's
/// latest time.
pub async fn publish(
    node: &Node,
    link: &Link,
    stamper: &super::publish::Stamper,
    id: Identity,
    recorder: Option<&Recorder>,
    publisher: Publisher<DiagnosticArray>,
) {
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    loop {
        tick.tick().await;
        if publisher.get_subscription_count(node) == 0 {
            continue;
        }
        let (health, time) = {
            let s = link.lock();
            (s.health.clone(), s.snapshot.as_ref().map_or(0.0, |x| x.view.time))
        };
        let m = DiagnosticArray {
            header: stamper.header(time),
            status: statuses(&id, &health, recorder.map(Recorder::status).as_ref()),
        };
        let _ = publisher.async_publish(m).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id() -> Identity {
        Identity {
            node: "/ribbon_actuator".into(),
            enclave: None,
            security_requested: false,
            record_path: None,
        }
    }

    fn level(h: &Health, part: &str) -> u8 {
        statuses(&id(), h, None)
            .into_iter()
            .find(|s| s.name.ends_with(part))
            .expect("every part is reported")
            .level
    }

    #[test]
    fn each_status_follows_its_thresholds() {
        let base = Health {
            realtime: true,
            rtf: 1.0,
            window_periods: 1000,
            ..Health::default()
        };
        assert!(
            statuses(&id(), &base, None)
                .iter()
                .all(|s| s.level == DiagnosticStatus::OK)
        );
        let with = |f: &dyn Fn(&mut Health)| {
            let mut h = base.clone();
            f(&mut h);
            h
        };
        // Real time: 0.99 and 0.9 are the thresholds; fast mode is never behind.
        assert_eq!(level(&with(&|h| h.rtf = RTF_OK), "real time"), 0);
        assert_eq!(level(&with(&|h| h.rtf = 0.97), "real time"), 1);
        assert_eq!(level(&with(&|h| h.rtf = RTF_WARN), "real time"), 1);
        assert_eq!(level(&with(&|h| h.rtf = 0.89), "real time"), 2);
        assert_eq!(level(&with(&|h| (h.rtf, h.realtime) = (0.5, false)), "real time"), 0);
        // Control period: none, up to 1 % of the second's periods, more.
        assert_eq!(level(&with(&|h| h.window_overruns = 1), "control period"), 1);
        assert_eq!(level(&with(&|h| h.window_overruns = 10), "control period"), 1);
        assert_eq!(level(&with(&|h| h.window_overruns = 11), "control period"), 2);
        // Snap onsets: 5 ms and 20 ms.
        assert_eq!(level(&with(&|h| h.worst_onset_lateness = 5e-3), "snap onsets"), 0);
        assert_eq!(level(&with(&|h| h.worst_onset_lateness = 6e-3), "snap onsets"), 1);
        assert_eq!(level(&with(&|h| h.worst_onset_lateness = 21e-3), "snap onsets"), 2);
        assert_eq!(level(&with(&|h| h.recent_rejected = true), "commands"), 1);
        assert_eq!(level(&with(&|h| h.recent_tracking_failure = true), "tracking"), 1);
        assert_eq!(level(&with(&|h| h.self_contact = true), "contact"), 1);
        let asked = Identity {
            security_requested: true,
            ..id()
        };
        let part = |i: &Identity, r: Option<&RecordStatus>, name: &str| {
            statuses(i, &base, r)
                .into_iter()
                .find(|s| s.name.ends_with(name))
                .unwrap()
                .level
        };
        let security = |i: &Identity| part(i, None, "security");
        assert_eq!(security(&asked), 1);
        let on = Identity {
            enclave: Some("/ribbon_actuator".into()),
            ..asked
        };
        assert_eq!(security(&on), 0);
        // Recording: on, or stopped by a failed write.
        let recording = Identity {
            record_path: Some("/tmp/r.mcap".into()),
            ..id()
        };
        let going = RecordStatus::default();
        assert_eq!(part(&recording, Some(&going), "recording"), 0);
        let stopped = RecordStatus {
            written: 10,
            stopped: Some("recording to /tmp/r.mcap stopped: No space left on device".into()),
        };
        assert_eq!(part(&recording, Some(&stopped), "recording"), 2);
        assert_eq!(part(&id(), None, "recording"), 0);
    }

    #[test]
    fn every_figure_is_finite_text() {
        let h = Health {
            realtime: true,
            rtf: 0.5,
            window_periods: 10,
            window_overruns: 3,
            work: [1e-4, 2e-3, 3e-3, 4e-3],
            last_onset_lateness: Some(2e-3),
            ..Health::default()
        };
        for s in statuses(&id(), &h, None) {
            assert!(s.name.starts_with("/ribbon_actuator: "), "{s:?}");
            for v in &s.values {
                assert!(!v.value.contains("NaN") && !v.value.contains("inf"), "{s:?}");
            }
        }
    }
}
