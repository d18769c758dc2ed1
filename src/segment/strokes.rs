//! Pump strokes: compression and extension phases from the displacement's trend, the
//! reversal between them located between samples, and each stroke's starting tank
//! pressure and knee (PHYSICS.md section 3).
//!
//! The direction of motion comes from a local least-squares slope over several samples
//! (never one noisy difference), with a dead band derived from the displacement's own
//! noise floor; at rest the direction is 0. At each reversal, straight lines fitted to the
//! samples either side are intersected, so each sample falls on the right side of it and
//! the turning length is known even when it lies between samples.

use crate::stats;

/// Half-width of the local slope window, samples.
const HALF_WINDOW: usize = 3;

/// The motion of the pump through a log.
#[derive(Debug, Clone, Default)]
pub struct Motion {
    /// per sample: +1 compressing (d falling), -1 extending, 0 at rest
    pub dir: Vec<i8>,
    /// per sample: compression speed `v = -dd/dt`, m/s (the phase's fitted speed; 0 at rest)
    pub speed: Vec<f64>,
    /// per sample i > 0: the turning length `d` when the motion reverses between samples
    /// i-1 and i, m
    pub turn: Vec<Option<f64>>,
}

/// One pump stroke: a compression phase and the extension after it.
#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    /// first sample of the compression
    pub start: usize,
    /// first sample of the extension (one past the compression)
    pub turn: usize,
    /// one past the last sample of the extension
    pub end: usize,
    /// length at the start of the compression, m
    pub d_top: f64,
    /// turning length at the bottom, m
    pub d_bottom: f64,
    /// compression speed, m/s
    pub speed: f64,
}

fn line_fit(t: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = t.len();
    if n < 2 {
        return None;
    }
    let tm = t.iter().sum::<f64>() / n as f64;
    let ym = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in t.iter().zip(y) {
        sxy += (a - tm) * (b - ym);
        sxx += (a - tm) * (a - tm);
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, ym - slope * tm))
}

/// Local slopes dd/dt by a least-squares line over `2 * HALF_WINDOW + 1` samples.
fn local_slopes(t: &[f64], d: &[f64]) -> Vec<f64> {
    let n = t.len();
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(HALF_WINDOW);
            let b = (i + HALF_WINDOW + 1).min(n);
            line_fit(&t[a..b], &d[a..b]).map(|(s, _)| s).unwrap_or(0.0)
        })
        .collect()
}

/// The motion of a log: direction per sample, phase speeds, reversals between samples.
pub fn motion(t: &[f64], d: &[f64]) -> Motion {
    let n = t.len().min(d.len());
    let mut m = Motion {
        dir: vec![0; n],
        speed: vec![0.0; n],
        turn: vec![None; n],
    };
    if n < 2 * HALF_WINDOW + 2 {
        return m;
    }
    let slopes = local_slopes(&t[..n], &d[..n]);
    let dt = stats::median(&t[..n].windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>());
    // Slope noise of a least-squares line over k samples: sigma_d / (dt sqrt(sum j^2)).
    let sum_j2: f64 = (1..=HALF_WINDOW).map(|j| 2.0 * (j * j) as f64).sum();
    let sigma_slope = stats::noise_floor(&d[..n]) / (dt * sum_j2.sqrt());
    let mut abs: Vec<f64> = slopes.iter().map(|s| s.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let typical = abs[(abs.len() * 95 / 100).min(abs.len() - 1)];
    let thr = (8.0 * sigma_slope).max(0.05 * typical).max(1e-12);
    let raw: Vec<i8> = slopes
        .iter()
        .map(|&s| {
            if s < -thr {
                1
            } else if s > thr {
                -1
            } else {
                0
            }
        })
        .collect();

    // Runs of one direction: (dir, first, one past last).
    let mut runs: Vec<(i8, usize, usize)> = Vec::new();
    for (i, &s) in raw.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.0 == s => r.2 = i + 1,
            _ => runs.push((s, i, i + 1)),
        }
    }
    // A moving run of one or two samples amid rest is noise.
    let mut k = 0;
    while k < runs.len() {
        if runs[k].0 != 0 && runs[k].2 - runs[k].1 <= 2 && runs.len() > 1 {
            let prev_rest = k == 0 || runs[k - 1].0 == 0;
            let next_rest = k + 1 == runs.len() || runs[k + 1].0 == 0;
            if prev_rest && next_rest {
                runs[k].0 = 0;
            }
        }
        if k > 0 && runs[k - 1].0 == runs[k].0 {
            runs[k - 1].2 = runs[k].2;
            runs.remove(k);
        } else {
            k += 1;
        }
    }
    let sigma_d = stats::noise_floor(&d[..n]);
    let tol = 10.0 * sigma_d + 1e-9;
    let inner = |r: &(i8, usize, usize)| {
        let (a, b) = (r.1, r.2);
        if b - a > 2 * HALF_WINDOW + 2 {
            (a + HALF_WINDOW, b - HALF_WINDOW)
        } else {
            (a, b)
        }
    };
    let moving_line = |r: &(i8, usize, usize)| {
        let (a, b) = inner(r);
        line_fit(&t[a..b], &d[a..b]).unwrap_or((slopes[a], d[a] - slopes[a] * t[a]))
    };
    // Between opposite moving runs the slope window smears the turn: either a direct
    // reversal or a dwell too short for the window to see. It is a dwell when the lines
    // either side meet well beyond the extreme length the samples reach; the dwell is
    // then the samples at that extreme.
    let mut k = 0;
    while k + 1 < runs.len() {
        let gap = runs[k + 1].0 == 0
            && k + 2 < runs.len()
            && runs[k + 1].2 - runs[k + 1].1 <= 2 * HALF_WINDOW + 1;
        let j = if gap { k + 2 } else { k + 1 };
        let (a, b) = (runs[k], runs[j]);
        if a.0 == 0 || b.0 == 0 || a.0 == b.0 || (!gap && runs[k + 1].0 == 0) {
            k += 1;
            continue;
        }
        let ((s0, b0), (s1, b1)) = (moving_line(&a), moving_line(&b));
        let tc = (b1 - b0) / (s0 - s1);
        let dc = s0 * tc + b0;
        let (lo, hi) = (
            a.2.saturating_sub(2 * HALF_WINDOW).max(a.1),
            (b.1 + 2 * HALF_WINDOW).min(b.2),
        );
        let seg = &d[lo..hi];
        let ext = if a.0 == 1 {
            seg.iter().fold(f64::INFINITY, |x, &y| x.min(y))
        } else {
            seg.iter().fold(f64::NEG_INFINITY, |x, &y| x.max(y))
        };
        let dwell = tc.is_finite() && (ext - dc).abs() > s0.abs() * dt + tol;
        if dwell {
            let at = |i: usize| (d[i] - ext).abs() <= tol;
            let first = (lo..hi).find(|&i| at(i)).unwrap_or(lo);
            let last = (lo..hi).rev().find(|&i| at(i)).unwrap_or(first) + 1;
            runs[k].2 = first;
            runs[j].1 = last;
            if gap {
                runs[k + 1] = (0, first, last);
            } else {
                runs.insert(k + 1, (0, first, last));
            }
            k += 2;
        } else {
            let mid = if gap {
                (runs[k + 1].1 + runs[k + 1].2) / 2
            } else {
                a.2
            };
            runs[k].2 = mid;
            runs[j].1 = mid;
            if gap {
                runs.remove(k + 1);
            }
            k += 1;
        }
    }
    runs.retain(|r| r.2 > r.1);
    // Each run as a line: moving runs by a least-squares line through their inner
    // samples, rest runs by the level they rest at (the extreme the motion reached; the
    // slope window labels a few moving samples at their edges as rest).
    let lines: Vec<(f64, f64)> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| {
            if r.0 != 0 {
                return moving_line(r);
            }
            let seg = &d[r.1..r.2];
            let bottom =
                (k > 0 && runs[k - 1].0 == 1) || (k + 1 < runs.len() && runs[k + 1].0 == -1);
            let top = (k > 0 && runs[k - 1].0 == -1) || (k + 1 < runs.len() && runs[k + 1].0 == 1);
            let level = if bottom && !top {
                let e = seg.iter().fold(f64::INFINITY, |x, &y| x.min(y));
                stats::median(
                    &seg.iter()
                        .copied()
                        .filter(|&x| x <= e + tol)
                        .collect::<Vec<_>>(),
                )
            } else if top && !bottom {
                let e = seg.iter().fold(f64::NEG_INFINITY, |x, &y| x.max(y));
                stats::median(
                    &seg.iter()
                        .copied()
                        .filter(|&x| x >= e - tol)
                        .collect::<Vec<_>>(),
                )
            } else {
                stats::median(seg)
            };
            (0.0, level)
        })
        .collect();
    // Corners: where consecutive runs' lines meet, clamped to the samples between the
    // moving runs' inner parts (rest runs may move their corner anywhere inside).
    let mut corners: Vec<f64> = Vec::with_capacity(runs.len());
    let mut snaps: Vec<f64> = Vec::with_capacity(runs.len());
    for w in 0..runs.len().saturating_sub(1) {
        let ((s0, b0), (s1, b1)) = (lines[w], lines[w + 1]);
        let (ra, rb) = (&runs[w], &runs[w + 1]);
        let lo = if ra.0 == 0 {
            t[ra.1]
        } else {
            t[inner(ra).1 - 1]
        };
        let hi = if rb.0 == 0 {
            t[rb.2 - 1]
        } else {
            t[inner(rb).0]
        };
        let tc = if (s0 - s1).abs() > 0.0 {
            (b1 - b0) / (s0 - s1)
        } else {
            0.5 * (lo + hi)
        };
        let tc = if tc.is_finite() {
            tc.clamp(lo.min(hi), hi.max(lo))
        } else {
            0.5 * (lo + hi)
        };
        corners.push(tc);
        // A sample on a corner, to the corner's own uncertainty, has not left the
        // displacement it had: it is at rest (PHYSICS.md section 3, "Motion between
        // samples").
        // The corner's time is as uncertain as the lines that meet there: each line's
        // value at the corner (a rest level, the median of n samples: 1.25 sigma_d /
        // sqrt(n); a moving line at its end: 2 sigma_d / sqrt(n)) over the difference of
        // their slopes. A sample within 3.5 of that is on the corner.
        let var_at_corner = |r: &(i8, usize, usize)| {
            let (a, b) = if r.0 == 0 { (r.1, r.2) } else { inner(r) };
            let c = if r.0 == 0 { 1.5625 } else { 4.0 };
            c / (b - a).max(1) as f64
        };
        let dv = (s0 - s1).abs().max(1e-12);
        let sigma_tc = sigma_d * (var_at_corner(ra) + var_at_corner(rb)).sqrt() / dv;
        snaps.push((3.5 * sigma_tc + 1e-6 * dt).min(0.25 * dt));
        let dc = if rb.0 == 0 {
            b1
        } else if ra.0 == 0 {
            b0
        } else {
            s0 * tc + b0
        };
        let snap = snaps[w];
        // the first sample at or after the corner (time is sorted: a binary search)
        let i = t.partition_point(|&x| x < tc - snap);
        if i > 0 && i < n {
            m.turn[i] = Some(dc);
        }
    }
    let mut w = 0;
    for i in 0..n {
        while w < corners.len() && t[i] >= corners[w] - snaps[w] {
            w += 1;
        }
        let on_corner = w > 0 && t[i] <= corners[w - 1] + snaps[w - 1];
        m.dir[i] = if on_corner { 0 } else { runs[w].0 };
        m.speed[i] = if m.dir[i] == 0 { 0.0 } else { -lines[w].0 };
    }
    m
}

/// The strokes of a log: each compression phase with the extension that follows it.
/// Compressions shorter than `min_travel` (m) are ignored.
pub fn strokes(d: &[f64], m: &Motion, min_travel: f64) -> Vec<Stroke> {
    let n = m.dir.len();
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if m.dir[i] != 1 {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && m.dir[i] == 1 {
            i += 1;
        }
        let turn = i;
        while i < n && m.dir[i] != 1 && m.dir[i] != -1 {
            i += 1;
        }
        while i < n && m.dir[i] == -1 {
            i += 1;
        }
        let end = i;
        let d_bottom = m.turn.get(turn).copied().flatten().unwrap_or(d[turn - 1]);
        let d_top = d[start];
        if d_top - d_bottom >= min_travel {
            out.push(Stroke {
                start,
                turn,
                end,
                d_top,
                d_bottom,
                speed: m.speed[start],
            });
        }
    }
    out
}

/// A stroke's starting tank pressure: the median of the readings around its start.
pub fn start_pressure(p: &[f64], s: &Stroke) -> f64 {
    let a = s.start.saturating_sub(3);
    let b = (s.start + 4).min(s.turn).max(a + 1).min(p.len());
    stats::median(&p[a..b])
}

/// The measured knee of a stroke: the length where the compressive force reaches
/// `p_gauge * A(d)` (the check valve opens when the chamber reaches the tank pressure).
/// Past the knee the force only creeps above that line as the tank fills, so the knee is
/// taken where the force comes within `3 sigma` (the force's noise floor) of it and stays
/// there for three samples, interpolated between samples. `area` is the pump's active
/// area as a function of d. None when the force never reaches it.
pub fn knee(
    d: &[f64],
    force: &[f64],
    s: &Stroke,
    p_gauge: f64,
    sigma: f64,
    area: impl Fn(f64) -> f64,
) -> Option<f64> {
    let level = -3.0 * sigma.max(0.0);
    let g = |i: usize| force[i] - p_gauge * area(d[i]) - level;
    let stays = |i: usize| (i..(i + 3).min(s.turn)).all(|j| g(j) >= 0.0);
    let first = (s.start..s.turn).find(|&i| stays(i))?;
    if first == s.start {
        return Some(d[first]);
    }
    let (g0, g1) = (g(first - 1), g(first));
    let f = if g0 < g1 { g0 / (g0 - g1) } else { 1.0 };
    Some(d[first - 1] + f.clamp(0.0, 1.0) * (d[first] - d[first - 1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Strokes between 104 and 4 mm at 10 mm/s, sampled at 20 Hz, with dwells of `dwell`
    /// s at both ends and a little displacement noise.
    fn triangle(n_strokes: usize, dwell: f64) -> (Vec<f64>, Vec<f64>) {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 2e-6).unwrap();
        let (mut t, mut d) = (vec![], vec![]);
        let period = 20.0 + 2.0 * dwell;
        let total = period * n_strokes as f64;
        let mut k = 0;
        loop {
            let tt = k as f64 * 0.05 + 0.013;
            if tt > total {
                break;
            }
            let ph = tt % period;
            let dd = if ph < 10.0 {
                0.104 - 0.01 * ph
            } else if ph < 10.0 + dwell {
                0.004
            } else if ph < 20.0 + dwell {
                0.004 + 0.01 * (ph - 10.0 - dwell)
            } else {
                0.104
            };
            t.push(tt);
            d.push(dd + noise.sample(&mut rng));
            k += 1;
        }
        (t, d)
    }

    fn truth(t: f64, dwell: f64) -> i8 {
        let ph = t % (20.0 + 2.0 * dwell);
        if ph < 10.0 {
            1
        } else if ph < 10.0 + dwell {
            0
        } else if ph < 20.0 + dwell {
            -1
        } else {
            0
        }
    }

    #[test]
    fn finds_strokes_and_reversals_between_samples() {
        for dwell in [0.0, 0.2, 0.5] {
            let (t, d) = triangle(3, dwell);
            let m = motion(&t, &d);
            let s = strokes(&d, &m, 0.01);
            assert_eq!(s.len(), 3, "dwell {dwell}: {s:?}");
            for st in &s {
                assert!((st.d_bottom - 0.004).abs() < 2e-5, "{st:?}");
                assert!((st.speed - 0.01).abs() < 1e-5, "{st:?}");
            }
            let wrong: Vec<usize> = (0..t.len())
                .filter(|&i| m.dir[i] != truth(t[i], dwell))
                .collect();
            // the very first sample of a log at rest can read either way
            assert!(
                wrong.iter().all(|&i| i == 0),
                "dwell {dwell}: wrong at {wrong:?}"
            );
        }
    }
}
