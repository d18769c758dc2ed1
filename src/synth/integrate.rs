//! The fixed-step integrator of the simulators and the sample recorder they share.

/// Classic fourth-order Runge-Kutta for `dy/dt = f(t, y)` from `t0` to `t1` with steps no
/// longer than `h_max`, stepping exactly onto every time in `breaks` that lies inside (the
/// kinks of the pump's area, a valve edge), so no step straddles a discontinuity.
pub(crate) fn rk4<const N: usize>(
    f: &impl Fn(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    y0: [f64; N],
    t1: f64,
    h_max: f64,
    breaks: &[f64],
) -> [f64; N] {
    let mut y = y0;
    let mut t = t0;
    let mut stops: Vec<f64> = breaks
        .iter()
        .copied()
        .filter(|b| *b > t0 && *b < t1)
        .collect();
    stops.sort_by(f64::total_cmp);
    stops.push(t1);
    for stop in stops {
        let span = stop - t;
        if span <= 0.0 {
            continue;
        }
        let n = (span / h_max).ceil().max(1.0) as usize;
        let h = span / n as f64;
        for i in 0..n {
            let ti = t + i as f64 * h;
            y = step(f, ti, &y, h);
        }
        t = stop;
    }
    y
}

fn step<const N: usize>(
    f: &impl Fn(f64, &[f64; N]) -> [f64; N],
    t: f64,
    y: &[f64; N],
    h: f64,
) -> [f64; N] {
    let add = |a: &[f64; N], k: &[f64; N], s: f64| -> [f64; N] {
        std::array::from_fn(|i| a[i] + s * k[i])
    };
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &add(y, &k1, 0.5 * h));
    let k3 = f(t + 0.5 * h, &add(y, &k2, 0.5 * h));
    let k4 = f(t + h, &add(y, &k3, h));
    std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Exponential relaxation of a pressure toward `p0` with time constant `tau` over `dt`
/// (the isothermal tank leak, PHYSICS.md section 3; `tau = infinity` holds it).
pub(crate) fn decay(p: f64, p0: f64, dt: f64, tau: f64) -> f64 {
    p0 + (p - p0) * (-dt / tau).exp()
}

/// Whether a sample at `ts` on a grid of `rate` Hz is the instant `start` itself (to the
/// recorder's rounding): a sample there sits on a corner of the motion, its displacement
/// has not left the value it had, so it is at rest (PHYSICS.md section 3, "Motion between
/// samples").
pub(crate) fn on_corner(ts: f64, start: f64, rate: f64) -> bool {
    (ts - start).abs() <= 1e-9 / rate
}

/// Collects samples on the grid `t_i = i / rate`, segment by segment.
pub(crate) struct Recorder {
    rate: f64,
    next: usize,
    /// sample times, s
    pub t: Vec<f64>,
    /// one vector per channel
    pub ch: Vec<Vec<f64>>,
}

impl Recorder {
    pub(crate) fn new(rate: f64, channels: usize) -> Recorder {
        Recorder {
            rate,
            next: 0,
            t: Vec::new(),
            ch: vec![Vec::new(); channels],
        }
    }

    /// The time of the next sample.
    pub(crate) fn time(&self) -> f64 {
        self.next as f64 / self.rate
    }

    /// Record every sample before `t_end` with `f(t)` giving the channels.
    pub(crate) fn fill_until(&mut self, t_end: f64, mut f: impl FnMut(f64) -> Vec<f64>) {
        // A sample on a boundary (to rounding) belongs to the segment that starts there.
        let eps = 1e-9 / self.rate;
        while self.time() < t_end - eps {
            let ts = self.time();
            let v = f(ts);
            for (c, x) in self.ch.iter_mut().zip(v) {
                c.push(x);
            }
            self.t.push(ts);
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_integrates_an_exponential_across_breaks() {
        let y = rk4(
            &|_t, y: &[f64; 1]| [-y[0]],
            0.0,
            [1.0],
            2.0,
            0.01,
            &[0.5, 1.333],
        );
        assert!((y[0] - (-2.0f64).exp()).abs() < 1e-10);
    }

    #[test]
    fn recorder_puts_boundary_samples_in_the_next_segment() {
        let mut r = Recorder::new(10.0, 1);
        r.fill_until(0.3, |_| vec![1.0]);
        r.fill_until(0.5, |_| vec![2.0]);
        assert_eq!(r.ch[0], vec![1.0, 1.0, 1.0, 2.0, 2.0]);
    }
}
