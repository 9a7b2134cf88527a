//! `ribbon-sim replay FILE [--check] [--json]`: re-simulates a node's recording
//! (`record.path`) from its inputs; with `--check`, compares every recorded output with the
//! replay's bit for bit (exit 0 identical, 1 with the first difference named).

use anyhow::{Context, Result};
use ribbon_actuator::ros::record::{Recording, Topic};
use ribbon_actuator::ros::replay::{WALL_CLOCK_FIELDS, replay};
use std::path::Path;
use std::process::ExitCode;

/// Replays `file`; prints a summary (a table, or one JSON object with `json`).
pub fn run(file: &Path, check: bool, json: bool) -> Result<ExitCode> {
    let rec = Recording::read(file).map_err(anyhow::Error::msg)?;
    let report = replay(&rec, check)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("{} cannot be replayed", file.display()))?;
    let recorded = |t: Topic| rec.counts.get(&t).copied().unwrap_or(0);
    let identical = check.then_some(report.first_difference.is_none());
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
    Ok(ExitCode::SUCCESS)
}
