//! Valve edges: where the `Valve` channel goes from 0 to 1 (PHYSICS.md sections 4 and 5).
//!
//! A valve-step or actuator log must start with the valve shut and open it once. The
//! command steps at some instant inside the sample interval that straddles the edge, so
//! an edge is reported as that interval, `(t_before, t_after]`.

use crate::{Error, Result};
use std::path::Path;

/// Where a log's valve opens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveEdge {
    /// index of the first sample that reads the valve open
    pub index: usize,
    /// time of the last sample with the valve shut, s
    pub t_before: f64,
    /// time of the first sample with the valve open, s
    pub t_after: f64,
}

impl ValveEdge {
    /// The middle of the interval in which the command stepped, s.
    pub fn t_mid(&self) -> f64 {
        0.5 * (self.t_before + self.t_after)
    }
}

/// Find the first 0 -> 1 edge of `valve` (threshold 0.5). `lines` (1-based file lines,
/// may be empty) and `path` name the place in error messages.
///
/// Errors: the valve already open at the first sample, no edge at all, or a log too
/// short to hold one.
pub fn valve_edge(t: &[f64], valve: &[f64], lines: &[usize], path: &Path) -> Result<ValveEdge> {
    let line = |i: usize| lines.get(i).copied().unwrap_or(0);
    let err = |message: String| Error::File {
        path: path.to_path_buf(),
        message,
    };
    if valve.len() < 2 || t.len() != valve.len() {
        return Err(err(format!(
            "a valve-step log needs at least 2 rows with time and Valve, found {} rows",
            valve.len().min(t.len())
        )));
    }
    let open = |v: f64| v.is_finite() && v >= 0.5;
    if open(valve[0]) {
        return Err(err(format!(
            "the valve is already open at the first row (line {}): a valve-step log must start with Valve = 0 and show the 0 -> 1 edge",
            line(0)
        )));
    }
    match (1..valve.len()).find(|&i| open(valve[i])) {
        Some(i) => Ok(ValveEdge { index: i, t_before: t[i - 1], t_after: t[i] }),
        None => Err(err(format!(
            "no valve edge: the Valve channel never goes from 0 to 1 in {} rows (lines {}-{}); this log cannot say when the valve opened",
            valve.len(),
            line(0),
            line(valve.len() - 1)
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_first_opening() {
        let t: Vec<f64> = (0..6).map(|i| i as f64 * 0.1).collect();
        let e = valve_edge(&t, &[0.0, 0.0, 0.0, 1.0, 1.0, 0.0], &[], Path::new("a.csv")).unwrap();
        assert_eq!(e.index, 3);
        assert!((e.t_mid() - 0.25).abs() < 1e-12);
    }

    #[test]
    fn refuses_missing_and_already_open_edges() {
        let t = [0.0, 1.0, 2.0];
        let e = valve_edge(&t, &[0.0, 0.0, 0.0], &[5, 6, 7], Path::new("a.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no valve edge") && e.contains("a.csv"), "{e}");
        let e = valve_edge(&t, &[1.0, 1.0, 1.0], &[5, 6, 7], Path::new("a.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("already open") && e.contains("line 5"), "{e}");
    }
}
