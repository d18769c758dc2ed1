//! Pump strokes: compression and extension phases from the displacement's trend, the
//! reversal between them located between samples, and each stroke's starting tank
//! pressure and knee (PHYSICS.md section 3).
//!
//! The motion they are cut from ([`motion`]) is [`super::motion`]'s.

pub use super::motion::{motion, motion_with_floor, Motion};
use crate::stats;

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
        let d_bottom = m.turn(turn).unwrap_or(d[turn - 1]);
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

/// The length at the top of a log's strokes, m: over every stroke that another comes
/// before, the turning length where its compression begins (the level of the rest at
/// the top, or the reversal between samples), or where no turn is found the longest
/// length between the extension and the compression; their median. None for a log of
/// fewer than two strokes. A log that begins inside a compression had its intake stroke
/// end there (PHYSICS.md section 3, "A log that starts in motion").
pub fn top(d: &[f64], m: &Motion, strokes: &[Stroke]) -> Option<f64> {
    let levels: Vec<f64> = strokes
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].end.saturating_sub(1), w[1].start.min(d.len() - 1));
            let highest = |xs: &mut dyn Iterator<Item = f64>| xs.reduce(f64::max);
            highest(&mut (a..=b).filter_map(|i| m.turn(i)))
                .or_else(|| highest(&mut d[a..=b].iter().copied()))
                .unwrap_or(w[1].d_top)
        })
        .collect();
    (!levels.is_empty()).then(|| stats::median(&levels))
}

/// The length at the bottom of a log's strokes, m: the median of their turning lengths
/// ([`Stroke::d_bottom`]); None for a log without strokes.
pub fn bottom(strokes: &[Stroke]) -> Option<f64> {
    let levels: Vec<f64> = strokes.iter().map(|s| s.d_bottom).collect();
    (!levels.is_empty()).then(|| stats::median(&levels))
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

    /// The top of the strokes is the length where each compression after the first
    /// begins, with or without a rest there, and the bottom where each turns; a log that
    /// begins inside its first compression has the same top.
    #[test]
    fn the_top_and_bottom_of_the_strokes_are_their_turning_lengths() {
        for dwell in [0.0, 0.2, 0.5] {
            let (t, d) = triangle(3, dwell);
            // from 1.5 s into the first compression, as a tester that logs late would
            let k = t.partition_point(|&x| x < 1.5);
            let (t, d) = (&t[k..], &d[k..]);
            let m = motion(t, d);
            let s = strokes(d, &m, 0.01);
            assert_eq!(s.len(), 3, "dwell {dwell}: {s:?}");
            let top = top(d, &m, &s).unwrap();
            assert!((top - 0.104).abs() < 2e-5, "dwell {dwell}: top {top}");
            let bottom = bottom(&s).unwrap();
            assert!((bottom - 0.004).abs() < 2e-5, "dwell {dwell}: {bottom}");
            assert_eq!(super::top(d, &m, &s[..1]), None);
        }
    }
}
