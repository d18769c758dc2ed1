//! The tests the rig can run next: a grid of one-log tests per kind, widened by the tests
//! the data set already holds (their speeds, pressures and sampling rates).
//!
//! - pump: speeds, start pressures, stroke counts, dwell at the top;
//! - actuator: tank pressures, speeds, the hold at the end;
//! - transient: step pressures, sampling rates.

use super::test::TestPlan;
use crate::dataset::{Dataset, Kind};
use crate::stats;
use crate::synth::{ActuatorPlan, PumpPlan, PumpRun, TransientPlan};
use crate::units::{KPA, MM};
use crate::Result;

/// What the data set's logs of one kind were: speeds (mm/s), start pressures (kPa gauge)
/// and the sampling rate (Hz).
#[derive(Debug, Clone, Default)]
pub struct Existing {
    /// crosshead speeds while moving, mm/s
    pub speeds_mm_s: Vec<f64>,
    /// tank gauge pressure at the start, kPa
    pub pressures_kpa: Vec<f64>,
    /// sampling rate, Hz (the median over logs), when there are logs
    pub sample_hz: Option<f64>,
}

/// Median sampling rate `1 / median(dt)`.
fn rate(t: &[f64]) -> Option<f64> {
    let dt: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    (!dt.is_empty()).then(|| 1.0 / stats::median(&dt))
}

/// Speed while moving: the median `|dd/dt|` over the samples faster than a tenth of the
/// fastest (m/s in, mm/s out, to 0.1 mm/s).
fn speed(t: &[f64], d: &[f64]) -> Option<f64> {
    let v: Vec<f64> = t
        .windows(2)
        .zip(d.windows(2))
        .filter(|(t, _)| t[1] > t[0])
        .map(|(t, d)| ((d[1] - d[0]) / (t[1] - t[0])).abs())
        .collect();
    let top = v.iter().copied().fold(0.0, f64::max);
    let moving: Vec<f64> = v.into_iter().filter(|x| *x > 0.1 * top).collect();
    (top > 0.0 && !moving.is_empty()).then(|| (stats::median(&moving) / MM * 10.0).round() / 10.0)
}

/// Median of the first finite readings (up to 5), Pa in, kPa out to 1 kPa.
fn start_pressure(p: &[f64]) -> Option<f64> {
    let first: Vec<f64> = p
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .take(5)
        .collect();
    (!first.is_empty()).then(|| (stats::median(&first) / KPA).round())
}

/// The tests of `kind` the data set holds.
pub fn existing(ds: &Dataset, kind: Kind) -> Result<Existing> {
    let mut e = Existing::default();
    let mut rates = Vec::new();
    let mut add = |t: &[f64], d: Option<&[f64]>, p: &[f64]| {
        rates.extend(rate(t));
        if let Some(v) = d.and_then(|d| speed(t, d)) {
            e.speeds_mm_s.push(v);
        }
        e.pressures_kpa.extend(start_pressure(p));
    };
    match kind {
        Kind::Pump => ds
            .pump_logs()?
            .iter()
            .for_each(|l| add(&l.t, Some(&l.d), &l.p_tank)),
        Kind::Actuator => ds
            .actuator_logs()?
            .iter()
            .for_each(|l| add(&l.t, Some(&l.d), &l.p_tank)),
        Kind::Transient => ds
            .transient_logs()?
            .iter()
            .for_each(|l| add(&l.t, None, &l.p_tank)),
    }
    e.sample_hz = (!rates.is_empty()).then(|| stats::median(&rates).round());
    Ok(e)
}

/// `grid` with `more` added, sorted, without near-duplicates (within 2 %).
fn merged(grid: &[f64], more: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = grid
        .iter()
        .chain(more)
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= 0.02 * b.abs().max(1e-9));
    v
}

/// Every candidate test of `kind`, one log each.
pub fn candidates(kind: Kind, existing: &Existing) -> Vec<TestPlan> {
    let mut out = Vec::new();
    match kind {
        Kind::Pump => {
            let base = PumpPlan {
                sample_hz: existing.sample_hz.unwrap_or(50.0),
                ..PumpPlan::default()
            };
            let speeds = merged(&[2.0, 5.0, 10.0, 20.0], &existing.speeds_mm_s);
            let starts = merged(&[0.0, 100.0, 200.0], &existing.pressures_kpa);
            for &speed_mm_s in &speeds {
                for &p_start_kpa in &starts {
                    for max_strokes in [3, 10] {
                        for dwell_top_s in [base.dwell_top_s, 5.0] {
                            out.push(TestPlan::Pump(PumpPlan {
                                runs: vec![PumpRun {
                                    speed_mm_s,
                                    p_start_kpa,
                                }],
                                max_strokes,
                                dwell_top_s,
                                target_kpa: base.target_kpa.max(p_start_kpa + 50.0),
                                ..base.clone()
                            }));
                        }
                    }
                }
            }
        }
        Kind::Actuator => {
            let base = ActuatorPlan {
                sample_hz: existing.sample_hz.unwrap_or(50.0),
                ..ActuatorPlan::default()
            };
            let speeds = merged(&[1.0, 2.0, 5.0, 10.0, 20.0], &existing.speeds_mm_s);
            let pressures = merged(&[100.0, 150.0, 200.0, 250.0], &existing.pressures_kpa);
            for &speed_mm_s in &speeds {
                for &p in &pressures {
                    for tail_s in [base.tail_s, 5.0] {
                        out.push(TestPlan::Actuator(ActuatorPlan {
                            p_t0_kpa: vec![p],
                            speed_mm_s,
                            tail_s,
                            ..base.clone()
                        }));
                    }
                }
            }
        }
        Kind::Transient => {
            let base = TransientPlan::default();
            let pressures = merged(
                &[50.0, 100.0, 150.0, 200.0, 250.0, 300.0],
                &existing.pressures_kpa,
            );
            let rates = merged(
                &[1000.0, 2000.0, 5000.0, 10000.0],
                &Vec::from_iter(existing.sample_hz),
            );
            for &p in &pressures {
                for &sample_hz in &rates {
                    out.push(TestPlan::Transient(TransientPlan {
                        p_t0_kpa: vec![p],
                        sample_hz,
                        ..base.clone()
                    }));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_data_sets_own_speed_joins_the_grid_once() {
        let e = Existing {
            speeds_mm_s: vec![5.0, 7.5],
            pressures_kpa: vec![150.0],
            sample_hz: Some(50.0),
        };
        let c = candidates(Kind::Actuator, &e);
        let speeds: Vec<f64> = c
            .iter()
            .filter_map(|t| match t {
                TestPlan::Actuator(a) => Some(a.speed_mm_s),
                _ => None,
            })
            .collect();
        assert!(speeds.contains(&7.5));
        // 6 speeds x 4 pressures x 2 holds
        assert_eq!(c.len(), 6 * 4 * 2);
    }

    #[test]
    fn speed_reads_a_ramp() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.02).collect();
        let d: Vec<f64> = t.iter().map(|t| (0.002 * (t - 0.5)).max(0.0)).collect();
        assert_eq!(speed(&t, &d), Some(2.0));
    }
}
