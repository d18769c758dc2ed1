//! The motion of a log between its samples (PHYSICS.md section 3, "Motion between
//! samples"): the direction per sample from a local least-squares slope over several
//! samples (never one noisy difference), with a dead band derived from the displacement's
//! own noise floor (at rest the direction is 0); runs of one direction; at each reversal,
//! straight lines fitted to the samples either side, intersected, so that each sample
//! falls on the right side of the turn and the turning length is known even when it lies
//! between samples.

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
    /// i-1 and i, m; NaN where it does not ([`Motion::turn`]: 8 bytes a sample, not the
    /// 16 of an `Option<f64>`)
    turn: Vec<f64>,
}

impl Motion {
    /// The turning length `d` (m) when the motion reverses between samples `i - 1` and
    /// `i`, None where it does not (or past the log).
    pub fn turn(&self, i: usize) -> Option<f64> {
        self.turn.get(i).copied().filter(|d| !d.is_nan())
    }

    /// `sgn(dd/dt)` at sample `i`: +1 extending, -1 compressing, 0 at rest (the
    /// actuator's view of the same motion, PHYSICS.md section 3: `-dir`).
    pub fn extension_dir(&self, i: usize) -> f64 {
        -f64::from(self.dir[i])
    }

    /// `dd/dt` at sample `i`, m/s: extension positive (the actuator's view, `-speed`).
    pub fn extension_speed(&self, i: usize) -> f64 {
        -self.speed[i]
    }

    /// A motion given by its extension speeds `dd/dt` (m/s) per sample, 0 at rest: for
    /// simulations whose motion is known, with no reversal between samples.
    pub fn from_extension_speeds(dd_dt: &[f64]) -> Motion {
        Motion {
            dir: dd_dt
                .iter()
                .map(|&v| -(v.signum() as i8) * (v != 0.0) as i8)
                .collect(),
            speed: dd_dt.iter().map(|v| -v).collect(),
            turn: vec![f64::NAN; dd_dt.len()],
        }
    }
}

/// A run of one direction: (direction, first sample, one past the last).
type Run = (i8, usize, usize);

/// `d = s t + b` by least squares: `(s, b)`, or none for fewer than two distinct times.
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

/// One log's samples with what every phase of [`motion`] shares.
struct Track<'a> {
    t: &'a [f64],
    d: &'a [f64],
    slopes: Vec<f64>,
    /// median sample interval, s
    dt: f64,
    /// the displacement's noise floor, m
    sigma_d: f64,
    /// a displacement within this of an extreme is at it: 10 sigma_d
    tol: f64,
}

impl Track<'_> {
    /// A run's inner samples: a long moving run without the slope window's reach at
    /// either end.
    fn inner(&self, r: &Run) -> (usize, usize) {
        let (a, b) = (r.1, r.2);
        if b - a > 2 * HALF_WINDOW + 2 {
            (a + HALF_WINDOW, b - HALF_WINDOW)
        } else {
            (a, b)
        }
    }

    /// A moving run's line `(slope, intercept)` through its inner samples.
    fn moving_line(&self, r: &Run) -> (f64, f64) {
        let (a, b) = self.inner(r);
        let s = self.slopes[a];
        line_fit(&self.t[a..b], &self.d[a..b]).unwrap_or((s, self.d[a] - s * self.t[a]))
    }

    /// Per sample, +1 falling, -1 rising or 0 at rest: the local slope beyond a dead band
    /// of 8 times the slope's noise, `sigma_d / (dt sqrt(sum j^2))`, or 5 % of the 95th
    /// percentile speed, whichever is larger.
    fn raw_directions(&self) -> Vec<i8> {
        let sum_j2: f64 = (1..=HALF_WINDOW).map(|j| 2.0 * (j * j) as f64).sum();
        let sigma_slope = self.sigma_d / (self.dt * sum_j2.sqrt());
        let mut abs: Vec<f64> = self.slopes.iter().map(|s| s.abs()).collect();
        // the 95th percentile's order statistic, without sorting the rest
        let at = (abs.len() * 95 / 100).min(abs.len() - 1);
        let typical = *abs.select_nth_unstable_by(at, f64::total_cmp).1;
        let thr = (8.0 * sigma_slope).max(0.05 * typical).max(1e-12);
        self.slopes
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
            .collect()
    }

    /// Between opposite moving runs the slope window smears the turn: either a direct
    /// reversal or a dwell too short for the window to see. It is a dwell when the lines
    /// either side meet well beyond the extreme length the samples reach; the dwell is
    /// then the samples at that extreme. Otherwise the turn is the middle of the gap.
    fn resolve_turns(&self, runs: &mut Vec<Run>) {
        let d = self.d;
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
            let ((s0, b0), (s1, b1)) = (self.moving_line(&a), self.moving_line(&b));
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
            let dwell = tc.is_finite() && (ext - dc).abs() > s0.abs() * self.dt + self.tol;
            if dwell {
                let at = |i: usize| (d[i] - ext).abs() <= self.tol;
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
    }

    /// Each run as a line: moving runs by a least-squares line through their inner
    /// samples, rest runs by the level they rest at (the extreme the motion reached; the
    /// slope window labels a few moving samples at their edges as rest).
    fn lines(&self, runs: &[Run]) -> Vec<(f64, f64)> {
        let tol = self.tol;
        runs.iter()
            .enumerate()
            .map(|(k, r)| {
                if r.0 != 0 {
                    return self.moving_line(r);
                }
                let seg = &self.d[r.1..r.2];
                let bottom =
                    (k > 0 && runs[k - 1].0 == 1) || (k + 1 < runs.len() && runs[k + 1].0 == -1);
                let top =
                    (k > 0 && runs[k - 1].0 == -1) || (k + 1 < runs.len() && runs[k + 1].0 == 1);
                let near = |keep: &dyn Fn(f64) -> bool| {
                    stats::median(&seg.iter().copied().filter(|&x| keep(x)).collect::<Vec<_>>())
                };
                let level = if bottom && !top {
                    let e = seg.iter().fold(f64::INFINITY, |x, &y| x.min(y));
                    near(&|x| x <= e + tol)
                } else if top && !bottom {
                    let e = seg.iter().fold(f64::NEG_INFINITY, |x, &y| x.max(y));
                    near(&|x| x >= e - tol)
                } else {
                    stats::median(seg)
                };
                (0.0, level)
            })
            .collect()
    }

    /// The corner between runs `ra` and `rb` (lines `la`, `lb`): where the lines meet,
    /// clamped to the samples between the moving runs' inner parts (a rest run may move
    /// its corner anywhere inside), with the length there and the time within which a
    /// sample is on it: `(t_c, d_c, snap)`.
    ///
    /// A sample on a corner, to the corner's own uncertainty, has not left the
    /// displacement it had: it is at rest (PHYSICS.md section 3). The corner's time is as
    /// uncertain as the lines that meet there: each line's value at the corner (a rest
    /// level, the median of n samples: 1.25 sigma_d / sqrt(n); a moving line at its end:
    /// 2 sigma_d / sqrt(n)) over the difference of their slopes. A sample within 3.5 of
    /// that is on the corner.
    fn corner(
        &self,
        (ra, rb): (&Run, &Run),
        (la, lb): ((f64, f64), (f64, f64)),
    ) -> (f64, f64, f64) {
        let t = self.t;
        let ((s0, b0), (s1, b1)) = (la, lb);
        let lo = if ra.0 == 0 {
            t[ra.1]
        } else {
            t[self.inner(ra).1 - 1]
        };
        let hi = if rb.0 == 0 {
            t[rb.2 - 1]
        } else {
            t[self.inner(rb).0]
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
        let var_at_corner = |r: &Run| {
            let (a, b) = if r.0 == 0 { (r.1, r.2) } else { self.inner(r) };
            let c = if r.0 == 0 { 1.5625 } else { 4.0 };
            c / (b - a).max(1) as f64
        };
        let dv = (s0 - s1).abs().max(1e-12);
        let sigma_tc = self.sigma_d * (var_at_corner(ra) + var_at_corner(rb)).sqrt() / dv;
        let snap = (3.5 * sigma_tc + 1e-6 * self.dt).min(0.25 * self.dt);
        let dc = if rb.0 == 0 {
            b1
        } else if ra.0 == 0 {
            b0
        } else {
            s0 * tc + b0
        };
        (tc, dc, snap)
    }
}

/// Runs of one direction; a moving run of one or two samples amid rest is noise.
fn runs_of(raw: &[i8]) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    for (i, &s) in raw.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.0 == s => r.2 = i + 1,
            _ => runs.push((s, i, i + 1)),
        }
    }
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
    runs
}

/// The motion of a log: direction per sample, phase speeds, reversals between samples.
pub fn motion(t: &[f64], d: &[f64]) -> Motion {
    let n = t.len().min(d.len());
    motion_with_floor(t, d, stats::noise_floor(&d[..n]))
}

/// [`motion`] for a caller that has found the noise floor of `d` already
/// (`sigma_d = `[`stats::noise_floor`] of its first `min(len t, len d)` samples, m).
pub fn motion_with_floor(t: &[f64], d: &[f64], sigma_d: f64) -> Motion {
    let n = t.len().min(d.len());
    let mut m = Motion {
        dir: vec![0; n],
        speed: vec![0.0; n],
        turn: vec![f64::NAN; n],
    };
    if n < 2 * HALF_WINDOW + 2 {
        return m;
    }
    let (t, d) = (&t[..n], &d[..n]);
    let track = Track {
        t,
        d,
        slopes: local_slopes(t, d),
        dt: stats::median(&t.windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>()),
        sigma_d,
        tol: 10.0 * sigma_d + 1e-9,
    };
    let mut runs = runs_of(&track.raw_directions());
    track.resolve_turns(&mut runs);
    let lines = track.lines(&runs);
    let mut corners: Vec<f64> = Vec::with_capacity(runs.len());
    let mut snaps: Vec<f64> = Vec::with_capacity(runs.len());
    for w in 0..runs.len().saturating_sub(1) {
        let (tc, dc, snap) = track.corner((&runs[w], &runs[w + 1]), (lines[w], lines[w + 1]));
        corners.push(tc);
        snaps.push(snap);
        // the first sample at or after the corner (time is sorted: a binary search)
        let i = t.partition_point(|&x| x < tc - snap);
        if i > 0 && i < n {
            m.turn[i] = dc;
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
