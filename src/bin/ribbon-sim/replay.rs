//! `ribbon-sim replay FILE [--check] [--json]`: re-simulates a node's recording
//! (`record.path`) from its inputs; with `--check`, compares every recorded output with the
//! replay's bit for bit. Exit status: 0 a finished recording (identical, with `--check`); 1
//! a difference, or a file that is not a recording of the node; 3 a recording that was not
//! finished (the node killed: it ends at its last flush) or is cut short (a crash during a
//! flush, a full disk, a copy cut short), replayed and checked to its last complete record,
//! identical so far; 4 a damaged file (bytes that are not records), likewise to where the
//! damage starts.

use anyhow::{Context, Result};
use ribbon_actuator::ros::mcap_scan::End;
use ribbon_actuator::ros::record::{Recording, Topic};
use ribbon_actuator::ros::replay::{WALL_CLOCK_FIELDS, replay_with};
use std::path::Path;
use std::process::ExitCode;

/// Replays `file`; prints a summary (a table, or one JSON object with `json`).
pub fn run(file: &Path, check: bool, json: bool) -> Result<ExitCode> {
    let rec = Recording::read(file).map_err(anyhow::Error::msg)?;
    // A bar on a terminal's standard error (indicatif draws nothing elsewhere), in simulated
    // seconds of the recording.
    let start = rec.start;
    let bar = indicatif::ProgressBar::new(rec.last_time.unwrap_or(start).saturating_sub(start) / 1_000_000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "replaying {bar:40} {pos}/{len} ms of simulated time, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let report = replay_with(&rec, check, &mut |t, _| {
        bar.set_position(t.saturating_sub(start) / 1_000_000)
    });
    bar.finish_and_clear();
    let report = report
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("{} cannot be replayed", file.display()))?;
    let recorded = |t: Topic| rec.counts.get(&t).copied().unwrap_or(0);
    let identical = check.then_some(report.first_difference.is_none());
    let last_time = rec.last_time.map_or(0.0, |t| t as f64 * 1e-9);
    // How the file ends, in words: where a cut or damaged file's complete records stop.
    let ending = match &rec.end {
        End::Complete => "complete".to_string(),
        e => format!(
            "{e}; cut after message {} at t = {last_time:.6} s: replayed{} to the last complete control period",
            rec.messages,
            if check { " and checked" } else { "" }
        ),
    };
    if json {
        let v = serde_json::json!({
            "file": file.display().to_string(),
            "node": rec.node,
            "periods": report.periods,
            "sim_time": report.sim_time,
            "input_periods": report.input_periods,
            "interrupted_periods": report.interrupted,
            "recorded": Topic::ALL
                .iter()
                .map(|t| (t.name().to_string(), serde_json::json!(recorded(*t))))
                .collect::<serde_json::Map<_, _>>(),
            "events": report.events.iter().map(|e| serde_json::json!({
                "sequence": e.sequence,
                "phi_left": e.phi_left,
                "phi_right": e.phi_right,
                "kind": e.kind,
                "end": e.end,
            })).collect::<Vec<_>>(),
            "compared": report.compared,
            "carried_from_the_recording": WALL_CLOCK_FIELDS,
            "identical": identical,
            "first_difference": report.first_difference,
            "end": match &rec.end {
                End::Complete => serde_json::json!({"kind": "complete"}),
                End::Unfinished => serde_json::json!({"kind": "unfinished"}),
                End::Cut { offset, size } => serde_json::json!({"kind": "cut", "offset": offset, "size": size}),
                End::Damaged { offset, why } => serde_json::json!({"kind": "damaged", "offset": offset, "why": why}),
            },
            "messages": rec.messages,
            "last_time": last_time,
            "ending": ending,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{}: node {}, {} control periods to t = {:.3} s, {} with inputs, {} interrupted",
            file.display(),
            rec.node,
            report.periods,
            report.sim_time,
            report.input_periods,
            report.interrupted
        );
        println!("  the file: {ending}");
        for t in Topic::ALL {
            println!(
                "  {:<24} {:>8} recorded{}",
                t.name(),
                recorded(t),
                report
                    .compared
                    .get(t.name())
                    .map_or(String::new(), |n| format!(", {n} compared"))
            );
        }
        for e in &report.events {
            println!(
                "  snap {}: {} ({}) at phi = ({:.4}, {:.4}) deg",
                e.sequence,
                e.kind,
                e.end,
                e.phi_left.to_degrees(),
                e.phi_right.to_degrees()
            );
        }
        match (check, &report.first_difference) {
            (false, _) => {}
            (true, None) => println!(
                "identical: every recorded output matches the replay bit for bit (the wall-clock fields {} carried from the recording)",
                WALL_CLOCK_FIELDS.join(", ")
            ),
            (true, Some(d)) => println!("different: {d}"),
        }
    }
    if let Some(d) = report.first_difference.as_ref().filter(|_| check) {
        if json {
            eprintln!("ribbon-sim: replay differs: {d}");
        }
        return Ok(ExitCode::from(1));
    }
    Ok(match &rec.end {
        End::Complete => ExitCode::SUCCESS,
        End::Unfinished | End::Cut { .. } => {
            eprintln!("ribbon-sim: {}: {ending}", file.display());
            ExitCode::from(3)
        }
        End::Damaged { .. } => {
            eprintln!("ribbon-sim: {}: {ending}", file.display());
            ExitCode::from(4)
        }
    })
}
