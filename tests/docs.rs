//! The reference pages against the code they describe: docs/parameters.md lists exactly the
//! declared parameters, each with its declared default.

use ribbon_actuator::params::{ParamMap, ParamValue};

/// A number as the page writes it: a literal, `pi`, or `K pi`.
fn number(text: &str) -> Option<f64> {
    let t = text.trim();
    match t.strip_suffix("pi").map(str::trim) {
        Some("") => Some(std::f64::consts::PI),
        Some(k) => k.parse::<f64>().ok().map(|k| k * std::f64::consts::PI),
        None => t.parse().ok(),
    }
}

/// Whether the page's `text` is the declared default `v` (numbers to 1e-12 relative: the
/// page writes `pi` where the declaration has its 16 digits).
fn same(text: &str, v: &ParamValue) -> bool {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
    match v {
        ParamValue::Bool(b) => text == b.to_string(),
        ParamValue::Integer(i) => text.parse::<i64>() == Ok(*i),
        ParamValue::Double(x) => number(text).is_some_and(|y| close(y, *x)),
        // An empty string is written "" on the page.
        ParamValue::String(s) => text == s || (s.is_empty() && text == "\"\""),
        ParamValue::DoubleArray(a) => {
            let inner = text.trim().trim_start_matches('[').trim_end_matches(']');
            let parts: Vec<Option<f64>> = inner.split(',').map(number).collect();
            parts.len() == a.len() && parts.iter().zip(a).all(|(p, x)| p.is_some_and(|p| close(p, *x)))
        }
    }
}

#[test]
fn the_parameters_page_lists_every_declared_parameter_with_its_default() {
    let page = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/parameters.md")).unwrap();
    // Rows: | `name` | type | default | meaning |
    let rows: Vec<(String, String)> = page
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (cells[1].trim_matches('`').to_string(), cells[3].to_string())
        })
        .collect();
    let declared = ParamMap::defaults();
    let mut names: Vec<&str> = declared.iter().map(|(n, _, _)| n).collect();
    let mut listed: Vec<&str> = rows.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    listed.sort_unstable();
    assert_eq!(listed, names, "the page's rows against the declared parameters");
    for (name, value, _) in declared.iter() {
        let (_, text) = rows.iter().find(|(n, _)| n == name).unwrap();
        assert!(same(text, value), "{name}: the page says {text}, declared {value:?}");
    }
}
