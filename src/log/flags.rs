//! What looks wrong in a log that was read: time gaps, time going backwards (an error
//! beyond half a sample interval, a flag within it), repeated time stamps, x10 decimal
//! jumps, coarse quantisation and missing samples (dropout cells). Values are flagged,
//! never repaired.

use super::missing::{missing_flags, Dropout};
use super::{Flag, FlagKind, Log, Quantity};
use crate::stats::upper_median;
use crate::units::display_unit;
use crate::{Error, Result};

/// The longest run of rows a misplaced decimal mark is looked for in.
const JUMP_RUN_MAX: usize = 100;

/// A gap is this many usual sample intervals.
const GAP_FACTOR: f64 = 10.0;

/// `x` with four significant digits, for messages.
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return x.to_string();
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 15) as usize;
    format!("{x:.decimals$}")
}

/// A flag on data rows `first..=last`, with their file lines.
pub(super) fn flag(
    log: &Log,
    kind: FlagKind,
    channel: &str,
    (first, last): (usize, usize),
    message: String,
) -> Flag {
    let line_of = |i: usize| log.row_lines.get(i).unwrap_or(0);
    Flag {
        kind,
        channel: Some(channel.to_string()),
        line: line_of(first),
        last_line: line_of(last),
        rows: (first, last),
        message,
        cell: None,
    }
}

/// At most this many distinct values over a channel flag it as coarsely quantised.
const COARSE_LEVELS: usize = 32;

/// Rows looked at a chunk at a time by [`unflagged_runs_skipped`].
const CHUNK: usize = 64;

/// The rows `1..len` that may flag something: those for which `quiet` (which must be
/// false wherever something could be flagged) is false, found a chunk at a time. A chunk
/// where `quiet` holds for every row (the common case) is tested without a branch per
/// row and passed over; a chunk with any other row yields every row of it.
fn unflagged_runs_skipped(
    len: usize,
    quiet: impl Fn(usize) -> bool,
) -> impl Iterator<Item = usize> {
    (1..len)
        .step_by(CHUNK)
        .filter(move |&a| !(a..(a + CHUNK).min(len)).fold(true, |all, i| all & quiet(i)))
        .flat_map(move |a| a..(a + CHUNK).min(len))
}

/// Logs with more rows than this are checked a channel per thread.
const PARALLEL_MIN_ROWS: usize = 100_000;

/// Check time and flag every canonical channel, and the `dropouts` the reader found.
/// Errors when time goes backwards by more than half the usual sample interval. A long
/// log is checked one channel per thread.
pub(crate) fn check(log: &mut Log, dropouts: &[Dropout]) -> Result<()> {
    let shared: &Log = log;
    let checked = shared.channels.iter().filter(|c| {
        matches!(
            c.quantity,
            Quantity::Displacement | Quantity::Force | Quantity::Pressure
        )
    });
    let (time, channels): (Result<(Vec<Flag>, Option<f64>)>, Vec<Vec<Flag>>) =
        if shared.rows > PARALLEL_MIN_ROWS {
            std::thread::scope(|scope| {
                let workers: Vec<_> = checked
                    .map(|c| scope.spawn(move || channel_flags(shared, c)))
                    .collect();
                let time = time_flags(shared);
                let channels = workers
                    .into_iter()
                    .map(|w| w.join().expect("a flag-check thread panicked"))
                    .collect();
                (time, channels)
            })
        } else {
            (
                time_flags(shared),
                checked.map(|c| channel_flags(shared, c)).collect(),
            )
        };
    let (mut flags, dt) = time?;
    flags.extend(channels.into_iter().flatten());
    flags.extend(missing_flags(log, dropouts));
    flags.sort_by_key(|f| f.line);
    log.flags = flags;
    log.sample_interval = dt;
    Ok(())
}

/// The time channel's flags (steps back within half a sample interval, repeats, gaps)
/// and the usual sample interval; an error when time goes further back.
fn time_flags(log: &Log) -> Result<(Vec<Flag>, Option<f64>)> {
    let mut flags = Vec::new();
    let Some(tc) = log.channel(Quantity::Time) else {
        return Ok((flags, None));
    };
    let t = &tc.values;
    // the upper median of the positive steps
    let steps = t.len().saturating_sub(1);
    let interval = upper_median(steps, |i| {
        let d = t[i + 1] - t[i];
        if d > 0.0 {
            d
        } else {
            f64::NAN
        }
    });
    let dt = interval.unwrap_or(0.0);
    let gap = if dt > 0.0 {
        GAP_FACTOR * dt
    } else {
        f64::INFINITY
    };
    // a step forward of at most a gap flags nothing: such runs are passed over a chunk
    // at a time, the others looked at row by row
    let flagless = |i: usize| {
        let d = t[i] - t[i - 1];
        d > 0.0 && d <= gap
    };
    for i in unflagged_runs_skipped(t.len(), flagless) {
        // a missing time stamp (NaN) is stepped over: the step is from the last one read
        if t[i].is_nan() {
            continue;
        }
        let Some(p) = (0..i).rev().find(|&j| !t[j].is_nan()) else {
            continue;
        };
        let d = t[i] - t[p];
        let line = log.row_lines.get(i).unwrap_or(0);
        let prev_line = log.row_lines.get(p).unwrap_or(0);
        if d < 0.0 {
            if -d > 0.5 * dt {
                let split = second_run(log, p, i, dt).unwrap_or_default();
                return Err(Error::Parse {
                    path: log.path.clone(),
                    line,
                    column: tc.column + 1,
                    message: format!(
                        "time goes backwards from {} s (line {prev_line}) to {} s; expected time that does not decrease{split}",
                        t[p], t[i]
                    ),
                });
            }
            let message = format!(
                "time steps back from {} s to {} s (within half a sample interval)",
                t[p], t[i]
            );
            flags.push(flag(
                log,
                FlagKind::TimeBackwards,
                &tc.name,
                (i, i),
                message,
            ));
        } else if d == 0.0 {
            let message = format!(
                "time stamp {} s repeats (line {prev_line} and this one)",
                t[i]
            );
            flags.push(flag(log, FlagKind::TimeRepeat, &tc.name, (i, i), message));
        } else if d > gap {
            let message = format!(
                "time jumps from {} s to {} s, {:.0} times the usual interval of {} s: rows are missing here",
                t[p],
                t[i],
                d / dt,
                significant(dt)
            );
            flags.push(flag(log, FlagKind::TimeGap, &tc.name, (i, i), message));
        }
    }
    Ok((flags, interval))
}

/// How near the first run's start a time that restarts must come, as a share of the
/// first run's span ([`second_run`]), or [`RESTART_INTERVALS`] sample intervals.
const RESTART_SHARE: f64 = 0.01;

/// See [`RESTART_SHARE`].
const RESTART_INTERVALS: f64 = 3.0;

/// How near its first value the tank pressure must return, as a share of its range over
/// the first run ([`second_run`]).
const RETURN_SHARE: f64 = 0.1;

/// When time going back from row `p` to row `i` looks like a second run pasted below the
/// first (time restarts within [`RESTART_SHARE`] of the first run's span, or
/// [`RESTART_INTERVALS`] sample intervals, of its first time stamp, and the tank
/// pressure returns to within [`RETURN_SHARE`] of its range of its first value, the
/// median of five readings each), the sentence that says so and how to split the file.
/// `dt` is the usual sample interval. None without a pressure channel: time alone could
/// be a clock reset.
fn second_run(log: &Log, p: usize, i: usize, dt: f64) -> Option<String> {
    let t = &log.channel(Quantity::Time)?.values;
    let pc = log.channel(Quantity::Pressure)?;
    let t0 = t.iter().copied().find(|x| !x.is_nan())?;
    let near = (RESTART_SHARE * (t[p] - t0)).max(RESTART_INTERVALS * dt);
    if !((t[i] - t0).abs() <= near) {
        return None;
    }
    let pv = &pc.values;
    let first = crate::stats::median(&pv[..(p + 1).min(5)]);
    let again = crate::stats::median(&pv[i..(i + 5).min(pv.len())]);
    let (lo, hi) = pv[..=p]
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !((again - first).abs() <= RETURN_SHARE * (hi - lo)) {
        return None;
    }
    let (unit, per) = display_unit(pc.quantity.dimension());
    let line = log.row_lines.get(i)?;
    let head = log.first_data_line.saturating_sub(1);
    let file = log.path.display();
    Some(format!(
        "; a second run seems to start at line {line}: time restarts near the first run's start ({t0} s) and \"{}\" returns to {} {unit}, near its first {} {unit}. Split the file there, its header (lines 1 to {head}) kept for both: `head -n {} {file} > run1.csv` and `(head -n {head} {file}; tail -n +{line} {file}) > run2.csv`",
        pc.name,
        significant(again / per),
        significant(first / per),
        line - 1,
    ))
}

/// One displacement, force or pressure channel's flags: runs of x10 decimal jumps and
/// coarse quantisation.
fn channel_flags(log: &Log, c: &super::Channel) -> Vec<Flag> {
    let mut flags = Vec::new();
    let (unit, per) = display_unit(c.quantity.dimension());
    let v = &c.values;
    let Some(step) = upper_median(v.len().saturating_sub(1), |i| {
        let d = (v[i + 1] - v[i]).abs();
        if d > 0.0 {
            d
        } else {
            f64::NAN
        }
    }) else {
        return flags;
    };
    // Candidate jumps: a step of many usual steps to a value that is x10 or /10 of one
    // that continues the previous value. A decimal mark misplaced in a run of rows
    // starts and ends with such jumps in opposite directions; a real fast change
    // (a stroke reversing) rarely comes back by exactly x10 too, so only pairs count.
    let steep = 8.0 * step;
    // no step of more than `steep`: no candidate
    let flat = |i: usize| !((v[i] - v[i - 1]).abs() > steep);
    let candidates: Vec<(usize, bool)> = unflagged_runs_skipped(v.len(), flat)
        .filter_map(|i| {
            let (p, x) = (v[i - 1], v[i]);
            let up = x.abs() > p.abs();
            let (small, big) = if up { (p, x) } else { (x, p) };
            let ratio = big / small;
            let fits = (big / 10.0 - small).abs() <= 3.0 * step;
            ((x - p).abs() > steep && (8.0..=12.5).contains(&ratio) && fits).then_some((i, up))
        })
        .collect();
    let mut k = 0;
    while k < candidates.len() {
        let (i, up) = candidates[k];
        let back = candidates[k + 1..]
            .iter()
            .position(|&(j, u)| u != up && j <= i + JUMP_RUN_MAX);
        let Some(b) = back else {
            k += 1;
            continue;
        };
        let j = candidates[k + 1 + b].0;
        let line = log.row_lines.get(i).unwrap_or(0);
        let last = log.row_lines.get(j - 1).unwrap_or(line);
        let (p, x) = (v[i - 1], v[i]);
        let message = format!(
            "\"{}\" jumps from {} to {} {unit} (x{}) and back on line {}: a misplaced decimal mark on lines {line} to {last}? Kept as written",
            c.name,
            p / per,
            x / per,
            if up { "10" } else { "0.1" },
            log.row_lines.get(j).unwrap_or(0),
        );
        flags.push(flag(
            log,
            FlagKind::DecimalJump,
            &c.name,
            (i, j - 1),
            message,
        ));
        k += 2 + b;
    }
    if v.len() >= 200 {
        let stride = (v.len() / 20_000).max(1);
        // the distinct values among every `stride`-th (equal as `==` says), counted until
        // there are more than a coarse export holds: most channels stop within a few
        // dozen samples
        let mut levels: Vec<f64> = Vec::with_capacity(COARSE_LEVELS + 1);
        for x in v.iter().step_by(stride).copied().filter(|x| x.is_finite()) {
            if !levels.contains(&x) {
                levels.push(x);
                if levels.len() > COARSE_LEVELS {
                    break;
                }
            }
        }
        if levels.len() >= 2 && levels.len() <= COARSE_LEVELS {
            let message = format!(
                "\"{}\" takes only {} distinct values over {} rows: a rounded export?",
                c.name,
                levels.len(),
                v.len()
            );
            let all = (0, v.len() - 1);
            let mut f = flag(log, FlagKind::CoarseQuantisation, &c.name, all, message);
            f.line = log.first_data_line;
            flags.push(f);
        }
    }
    flags
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{Channel, Format, Sign};

    fn log(t: Vec<f64>, d: Vec<f64>) -> Log {
        let ch = |quantity, name: &str, column, values: Vec<f64>| Channel {
            quantity,
            name: name.into(),
            unit: String::new(),
            sign: Sign::TensionPositive,
            column,
            values,
        };
        let rows = t.len();
        Log {
            path: "x.csv".into(),
            format: Format {
                delimiter: ',',
                decimal: '.',
                encoding: "UTF-8".into(),
            },
            metadata: vec![],
            channels: vec![
                ch(Quantity::Time, "Time", 0, t),
                ch(Quantity::Displacement, "Extension", 1, d),
            ],
            rows,
            first_data_line: 3,
            row_lines: (3..3 + rows).collect(),
            flags: vec![],
            sample_interval: None,
        }
    }

    fn ramp(n: usize) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let d = t.iter().map(|t| 1e-3 * (0.5 + 0.02 * t * 10.0)).collect();
        (t, d)
    }

    /// A channel of at most 32 distinct values (among the sampled rows, `==` equal,
    /// `-0` and `0` one value) is flagged with its count; one of 33 or more is not. The
    /// count is the one sorting and deduplicating the samples gives.
    #[test]
    fn a_channel_of_few_values_is_flagged_with_their_count() {
        let n = 45_000;
        let stride = (n / 20_000).max(1);
        for levels in [1usize, 4, 31, 32, 400] {
            let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
            let mut d: Vec<f64> = (0..n)
                .map(|i| 1e-3 * (1.0 + ((i / stride * 7) % levels) as f64))
                .collect();
            // a zero and a negative zero among the samples: one level more, not two
            (d[0], d[stride]) = (0.0, -0.0);
            let mut sorted: Vec<f64> = d.iter().step_by(stride).copied().collect();
            sorted.sort_unstable_by(|a, b| a.total_cmp(b));
            sorted.dedup();
            let count = sorted.len();
            assert_eq!(count, levels + 1);
            let mut l = log(t, d);
            check(&mut l, &[]).unwrap();
            let coarse: Vec<_> = l
                .flags
                .iter()
                .filter(|f| f.kind == FlagKind::CoarseQuantisation)
                .collect();
            if count <= 32 {
                assert_eq!(coarse.len(), 1, "{levels} levels: {:?}", l.flags);
                let says = format!("takes only {count} distinct values");
                assert!(coarse[0].message.contains(&says), "{}", coarse[0].message);
            } else {
                assert!(coarse.is_empty(), "{levels} levels: {coarse:?}");
            }
        }
    }

    #[test]
    fn a_decimal_run_is_flagged_where_it_starts() {
        let (t, mut d) = ramp(60);
        for v in &mut d[30..33] {
            *v *= 10.0;
        }
        let mut l = log(t, d);
        check(&mut l, &[]).unwrap();
        let f: Vec<_> = l
            .flags
            .iter()
            .filter(|f| f.kind == FlagKind::DecimalJump)
            .collect();
        assert_eq!(f.len(), 1, "{:?}", l.flags);
        assert_eq!(f[0].line, 33);
    }

    #[test]
    fn a_real_drop_is_not_a_decimal_jump() {
        let (t, mut d) = ramp(60);
        for v in &mut d[30..] {
            *v /= 10.0;
        }
        let mut l = log(t, d);
        check(&mut l, &[]).unwrap();
        assert!(l.flags.is_empty(), "{:?}", l.flags);
    }

    #[test]
    fn gaps_repeats_and_backwards_time() {
        let mut l = log(vec![0.0, 0.1, 0.1, 0.2, 5.0, 5.1], vec![0.0; 6]);
        check(&mut l, &[]).unwrap();
        let kinds: Vec<_> = l.flags.iter().map(|f| (f.kind, f.line)).collect();
        assert_eq!(
            kinds,
            vec![(FlagKind::TimeRepeat, 5), (FlagKind::TimeGap, 7)]
        );
        let mut l = log(vec![0.0, 0.1, 0.2, 0.19, 0.3], vec![0.0; 5]);
        check(&mut l, &[]).unwrap();
        assert_eq!(l.flags[0].kind, FlagKind::TimeBackwards);
        let mut l = log(vec![0.0, 0.1, 0.2, 0.05, 0.3], vec![0.0; 5]);
        let e = check(&mut l, &[]).unwrap_err().to_string();
        assert!(
            e.starts_with("x.csv:6:1:") && e.contains("backwards"),
            "{e}"
        );
    }

    /// A missing time stamp (NaN) is stepped over: the next one is checked against the
    /// last one read, so time that goes back across it is still seen.
    #[test]
    fn time_is_checked_across_a_missing_stamp() {
        let mut l = log(vec![0.0, 0.1, 0.2, f64::NAN, 0.3, 0.4], vec![0.0; 6]);
        check(&mut l, &[]).unwrap();
        assert!(l.flags.is_empty(), "{:?}", l.flags);
        let mut l = log(vec![0.0, 0.1, 0.2, f64::NAN, 0.05, 0.4], vec![0.0; 6]);
        let e = check(&mut l, &[]).unwrap_err().to_string();
        assert!(
            e.starts_with("x.csv:7:1:") && e.contains("from 0.2 s (line 5)"),
            "{e}"
        );
        let mut l = log(vec![0.0, 0.1, 0.2, f64::NAN, 0.18, 0.4], vec![0.0; 6]);
        check(&mut l, &[]).unwrap();
        assert_eq!(l.flags[0].kind, FlagKind::TimeBackwards);
        assert_eq!(l.flags[0].line, 7);
    }
}
