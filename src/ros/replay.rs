//! Replaying a recording (`ribbon-sim replay`): the node's control periods re-run from the
//! recorded inputs, each at the simulated time it was taken, and, with the check, every
//! recorded output compared with the replay's bit for bit.
//!
//! The simulation of a period depends on its inputs only ([`Core`]), so a replay reproduces
//! the recorded run exactly, in fast or realtime mode alike. What the wall clock gave the
//! recorded run is carried from the recording into the compared message instead of
//! re-computed ([`WALL_CLOCK_FIELDS`]); every other byte is compared.

use super::msg;
use super::node::publish::{Stamper, joint_state, ribbon_state, stamped_event};
use super::node::sim_thread::{Core, Output, Snapshot, reset_reply};
use super::record::{Published, Recording, Topic, cdr, from_cdr, nanos};
use crate::Real;
use crate::actuator::Actuator;
use crate::config::SimConfig;
use std::collections::BTreeMap;

/// The `state` fields that the wall clock gives, taken from the recording when comparing:
/// the real-time factor and overruns (wall time per simulated time), and the distance to
/// snap and the margins, which the scout thread answers in wall time (the latest answer
/// when the state was made).
pub const WALL_CLOCK_FIELDS: [&str; 7] = [
    "real_time_factor",
    "overruns",
    "distance_to_snap",
    "margin_left_positive",
    "margin_left_negative",
    "margin_right_positive",
    "margin_right_negative",
];

/// What a replay did and found.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Control periods simulated.
    pub periods: u64,
    /// Simulated time at the end (s).
    pub sim_time: Real,
    /// Control periods that took recorded inputs.
    pub input_periods: usize,
    /// Control periods interrupted as the recording says.
    pub interrupted: usize,
    /// The replay's snap events, as it would publish them.
    pub events: Vec<msg::SnapEvent>,
    /// Recorded outputs compared, by topic name.
    pub compared: BTreeMap<&'static str, usize>,
    /// The first difference, if any (with the check).
    pub first_difference: Option<String>,
}

/// Where `a` and `b` (the same message type) first differ, by field.
fn first_field<M: serde::Serialize>(recorded: &M, replayed: &M) -> String {
    let (a, b) = (serde_json::to_value(recorded), serde_json::to_value(replayed));
    let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) = (a, b) else {
        return "the bytes".into();
    };
    for (k, va) in &a {
        let vb = b.get(k);
        if vb != Some(va) {
            return format!(
                "field {k}: recorded {va}, replayed {}",
                vb.map_or("none".into(), |v| v.to_string())
            );
        }
    }
    "the bytes (the fields read back equal)".into()
}

/// Compares a recorded `state` or `joint_states` message with the replay's snapshot.
fn compare(p: &Published, snap: &Snapshot, stamper: &Stamper) -> Result<(), String> {
    let when = format!("{} at t = {:.9} s", p.topic.name(), p.time as Real * 1e-9);
    match p.topic {
        Topic::State => {
            let rec: msg::RibbonState = from_cdr(&p.data).map_err(|e| format!("{when}: unreadable: {e}"))?;
            let mut m = ribbon_state(stamper, snap);
            m.real_time_factor = rec.real_time_factor;
            m.overruns = rec.overruns;
            m.distance_to_snap = rec.distance_to_snap;
            m.margin_left_positive = rec.margin_left_positive;
            m.margin_left_negative = rec.margin_left_negative;
            m.margin_right_positive = rec.margin_right_positive;
            m.margin_right_negative = rec.margin_right_negative;
            if cdr(&m) != p.data {
                return Err(format!("{when}: {}", first_field(&rec, &m)));
            }
        }
        Topic::JointStates => {
            let m = joint_state(stamper, &snap.view);
            if cdr(&m) != p.data {
                let rec: msg::JointState = from_cdr(&p.data).map_err(|e| format!("{when}: unreadable: {e}"))?;
                return Err(format!("{when}: {}", first_field(&rec, &m)));
            }
        }
        _ => {}
    }
    Ok(())
}

/// Replays `rec`; with `check`, compares every recorded output and stops at the first
/// difference. An error is a recording that cannot be replayed at all.
pub fn replay(rec: &Recording, check: bool) -> Result<Report, String> {
    replay_with(rec, check, &mut |_, _| {})
}

/// [`replay`], telling `progress` now and then (every 1000 control periods) the simulated
/// time reached and the recording's last (ns), for a progress bar.
pub fn replay_with(rec: &Recording, check: bool, progress: &mut dyn FnMut(u64, u64)) -> Result<Report, String> {
    let cfg = SimConfig::from_params(&rec.params).map_err(|e| e.to_string())?;
    let max_angle = rec.params.double("command.max_angle").map_err(|e| e.to_string())?;
    let frame_id = rec.params.text("frame_id").map_err(|e| e.to_string())?.to_string();
    let stamper = Stamper::with_epoch(rec.stamp_epoch, frame_id);
    let actuator = Actuator::new(&cfg, max_angle).map_err(|e| e.to_string())?;
    let mut core = Core::new(actuator, rec.params.clone());
    if nanos(core.time()) != rec.start {
        return Err(format!(
            "the recording starts at {} ns, the base state at {} ns",
            rec.start,
            nanos(core.time())
        ));
    }
    let mut timed: Vec<&Published> = rec.published.iter().filter(|p| p.topic != Topic::SnapEvents).collect();
    timed.sort_by_key(|p| p.time);
    let recorded_events: Vec<&Published> = rec.published.iter().filter(|p| p.topic == Topic::SnapEvents).collect();
    let end = [
        rec.inputs.keys().last().copied(),
        rec.interrupted.keys().last().copied(),
        timed.last().map(|p| p.time),
        rec.reset_replies.last().map(|r| r.0),
        recorded_events.iter().map(|p| p.time).max(),
    ]
    .into_iter()
    .flatten()
    .max()
    .unwrap_or(rec.start);

    let mut report = Report::default();
    let mut latest: Option<Snapshot> = None;
    let mut next = 0;
    let mut replies = Vec::new();
    let mut difference = None;
    let mut applied = std::collections::BTreeSet::new();
    let note = |report: &mut Report, topic: Topic| *report.compared.entry(topic.name()).or_insert(0) += 1;
    while nanos(core.time()) <= end && difference.is_none() {
        let t = nanos(core.time());
        if report.periods % 1000 == 0 {
            progress(t, end);
        }
        let inputs = rec.inputs.get(&t).cloned().unwrap_or_default();
        if rec.inputs.contains_key(&t) {
            report.input_periods += 1;
            applied.insert(t);
        }
        // A period the node interrupted stops after the same steps here, at the same state.
        let interrupted = rec.interrupted.get(&t).copied();
        let period = match interrupted {
            Some(steps) => core.period_with(inputs, &mut |_| {}, &mut |k, _| k == steps),
            None => core.period(inputs),
        };
        report.periods += 1;
        if let Some(r) = &period.reset {
            replies.push((t, reset_reply(r)));
        }
        let as_recorded = match (&period.output, interrupted) {
            (Output::Interrupted { steps: k, .. }, Some(steps)) => *k == steps,
            (Output::Interrupted { .. }, None) => false,
            (_, interrupted) => interrupted.is_none(),
        };
        match period.output {
            Output::Idle {
                time,
                rejected,
                margins,
            } => {
                if let Some(s) = latest.as_mut() {
                    s.at_rest(time, rejected, margins);
                }
            }
            Output::Snapshot(s, _) => latest = Some(s),
            Output::Interrupted { .. } => report.interrupted += 1,
        }
        if check
            && difference.is_none()
            && !as_recorded
            && let Some(steps) = interrupted
        {
            difference = Some(format!(
                "the control period at t = {:.9} s: interrupted after {steps} dynamic steps in the recording, not in the replay (it took fewer)",
                t as Real * 1e-9
            ));
        }
        report
            .events
            .extend(period.events.into_iter().map(|e| stamped_event(&stamper, e)));
        if !check {
            continue;
        }
        let now = nanos(core.time());
        while difference.is_none() && next < timed.len() && timed[next].time <= now {
            let p = timed[next];
            difference = if p.time < now {
                Some(format!(
                    "{} at t = {:.9} s: no control period of the replay ends then",
                    p.topic.name(),
                    p.time as Real * 1e-9
                ))
            } else if let Some(s) = &latest {
                compare(p, s, &stamper).err()
            } else {
                Some(format!(
                    "{} at t = {:.9} s: the replay has no state yet",
                    p.topic.name(),
                    p.time as Real * 1e-9
                ))
            };
            note(&mut report, p.topic);
            next += 1;
        }
        let mut k = report.compared.get(Topic::SnapEvents.name()).copied().unwrap_or(0);
        while difference.is_none() && k < recorded_events.len().min(report.events.len()) {
            let (p, e) = (recorded_events[k], &report.events[k]);
            if cdr(e) != p.data {
                difference = Some(match from_cdr::<msg::SnapEvent>(&p.data) {
                    Ok(r) => format!("snap event {}: {}", k + 1, first_field(&r, e)),
                    Err(e) => format!("snap event {}: unreadable: {e}", k + 1),
                });
            }
            note(&mut report, Topic::SnapEvents);
            k += 1;
        }
    }
    report.sim_time = core.time();
    if check && difference.is_none() {
        let missed = rec.inputs.keys().find(|t| !applied.contains(*t));
        difference = if let Some(t) = missed {
            Some(format!(
                "inputs at t = {:.9} s: no control period of the replay starts then",
                *t as Real * 1e-9
            ))
        } else if recorded_events.len() != report.events.len() {
            Some(format!(
                "snap events: {} recorded, {} replayed",
                recorded_events.len(),
                report.events.len()
            ))
        } else if replies.len() != rec.reset_replies.len() {
            Some(format!(
                "reset answers: {} recorded, {} replayed",
                rec.reset_replies.len(),
                replies.len()
            ))
        } else {
            replies
                .iter()
                .zip(&rec.reset_replies)
                .find(|(a, b)| a != b)
                .map(|(a, b)| {
                    format!(
                        "the reset at t = {:.9} s: recorded {:?}, replayed {:?}",
                        b.0 as Real * 1e-9,
                        b.1,
                        a.1
                    )
                })
        };
        *report.compared.entry(Topic::Reset.name()).or_insert(0) += replies.len();
    }
    report.first_difference = difference;
    Ok(report)
}
