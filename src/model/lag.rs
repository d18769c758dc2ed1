//! `sensor-lag` (PHYSICS.md section 6): a transducer that follows its input through a
//! first-order lag, `tau dy/dt = u - y`, started settled (`y(t_0) = u(t_0)`).
//!
//! Between two samples the input is taken as linear (a first-order hold), which the lag
//! integrates exactly: with `h = t_i - t_{i-1}`, `e = exp(-h / tau)` and `c = tau / h`,
//!
//! ```text
//! y_i = e y_{i-1} + b0 u_{i-1} + b1 u_i,   b1 = 1 - c (1 - e),   b0 = c (1 - e) - e
//! ```
//!
//! (`e + b0 + b1 = 1`: a settled sensor reads a constant input exactly, and a ramp of
//! slope `s` is read `tau s` late). `tau = 0` reads the input itself. A step of no time
//! (`h <= 0`, a repeated time stamp) leaves the reading where it was.
//!
//! [`LagRows`] carries each sample's row of derivatives with the value, so a fit streams
//! the lagged readings' sensitivities with them: the rows lag as the values do, and the
//! lag's own parameter gets `dy_i/dtau = de y_{i-1} + db0 u_{i-1} + db1 u_i + e dy_{i-1}/dtau`.

/// One step's coefficients and their derivatives in `tau`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// `e = exp(-h / tau)`, the weight of the previous reading
    pub e: f64,
    /// the weight of the previous input
    pub b0: f64,
    /// the weight of this input
    pub b1: f64,
    /// `de/dtau`, `db0/dtau`, `db1/dtau`
    pub d: [f64; 3],
}

impl Coefficients {
    /// The coefficients of a step of `h` seconds through a lag of `tau` seconds (the
    /// module's equation); `tau <= 0` is no lag, `h <= 0` no step.
    pub fn of(h: f64, tau: f64) -> Coefficients {
        if !(h > 0.0) {
            return Coefficients {
                e: 1.0,
                b0: 0.0,
                b1: 0.0,
                d: [0.0; 3],
            };
        }
        if !(tau > 1e-9 * h) {
            // the limit tau -> 0: y = u, dy/dtau = -(u_i - u_{i-1}) / h
            return Coefficients {
                e: 0.0,
                b0: 0.0,
                b1: 1.0,
                d: [0.0, 1.0 / h, -1.0 / h],
            };
        }
        let x = h / tau;
        let e = (-x).exp();
        let one_e = -(-x).exp_m1();
        let c = tau / h;
        let de = e * x / tau;
        Coefficients {
            e,
            b0: c * one_e - e,
            b1: 1.0 - c * one_e,
            d: [de, one_e / h - e / tau - de, -one_e / h + e / tau],
        }
    }
}

/// A lag's reading along one log, sample by sample.
#[derive(Debug, Clone, Copy)]
pub struct Lag {
    tau: f64,
    /// the previous sample's time, input and reading
    prev: Option<(f64, f64, f64)>,
}

impl Lag {
    /// A lag of `tau` seconds, not yet started.
    pub fn new(tau: f64) -> Lag {
        Lag { tau, prev: None }
    }

    /// The reading at time `t` of input `u` (the first sample reads `u`).
    pub fn step(&mut self, t: f64, u: f64) -> f64 {
        let y = match self.prev {
            None => u,
            Some((t0, u0, y0)) => {
                let c = Coefficients::of(t - t0, self.tau);
                c.e * y0 + c.b0 * u0 + c.b1 * u
            }
        };
        self.prev = Some((t, u, y));
        y
    }

    /// Lag a whole channel in place, sampled at `t`.
    pub fn apply(tau: f64, t: &[f64], u: &mut [f64]) {
        let mut lag = Lag::new(tau);
        for (ti, ui) in t.iter().zip(u.iter_mut()) {
            *ui = lag.step(*ti, *ui);
        }
    }
}

/// [`Lag`] with each sample's row of derivatives: the input's row is lagged with it, and
/// the lag's own parameter, at position `tau_at` of the row (None: not fitted), gets its
/// derivative. Rows are in whatever units the caller's are; `dtau_dx` converts the
/// derivative in `tau` (s) to the caller's parameter.
#[derive(Debug, Clone)]
pub struct LagRows {
    tau: f64,
    tau_at: Option<usize>,
    dtau_dx: f64,
    prev: Option<(f64, f64, f64)>,
    u_row: Vec<f64>,
    y_row: Vec<f64>,
}

impl LagRows {
    /// A lag of `tau` seconds over rows of `len` entries.
    pub fn new(tau: f64, tau_at: Option<usize>, dtau_dx: f64, len: usize) -> LagRows {
        LagRows {
            tau,
            tau_at,
            dtau_dx,
            prev: None,
            u_row: vec![0.0; len],
            y_row: vec![0.0; len],
        }
    }

    /// The reading at `t` of input `u` with derivatives `row` (replaced by the reading's).
    pub fn step(&mut self, t: f64, u: f64, row: &mut [f64]) -> f64 {
        let y = match self.prev {
            None => {
                self.y_row.copy_from_slice(row);
                u
            }
            Some((t0, u0, y0)) => {
                let c = Coefficients::of(t - t0, self.tau);
                for ((yr, ur0), ur) in self.y_row.iter_mut().zip(&self.u_row).zip(&*row) {
                    *yr = c.e * *yr + c.b0 * ur0 + c.b1 * ur;
                }
                if let Some(k) = self.tau_at {
                    self.y_row[k] += (c.d[0] * y0 + c.d[1] * u0 + c.d[2] * u) * self.dtau_dx;
                }
                c.e * y0 + c.b0 * u0 + c.b1 * u
            }
        };
        self.u_row.copy_from_slice(row);
        row.copy_from_slice(&self.y_row);
        self.prev = Some((t, u, y));
        y
    }
}

/// The lags of a kind's readings, s (0: the reading is the input).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorLag {
    /// `tau_F`, the force transducer's
    pub force: f64,
    /// `tau_P`, the tank-pressure transducer's
    pub pressure: f64,
}

impl SensorLag {
    /// The lags of a model file, zero when it has no `sensor-lag`.
    pub fn of_model_file(m: &crate::modelfile::ModelFile) -> SensorLag {
        use crate::effect::param::{TAU_F, TAU_P};
        if !m.effects.contains(&crate::model::Effect::SensorLag) {
            return SensorLag::default();
        }
        let get = |p: crate::effect::param::Param| {
            p.si_or_baseline(m.kind, |name| m.value(name).filter(|v| v.is_finite()))
                .abs()
        };
        SensorLag {
            force: get(TAU_F),
            pressure: get(TAU_P),
        }
    }

    /// Whether either reading lags.
    pub fn any(&self) -> bool {
        self.force != 0.0 || self.pressure != 0.0
    }

    /// Lag a log's force and tank-pressure readings in place, sampled at `t`.
    pub fn apply(&self, t: &[f64], force: &mut [f64], pressure: &mut [f64]) {
        if self.force != 0.0 {
            Lag::apply(self.force, t, force);
        }
        if self.pressure != 0.0 {
            Lag::apply(self.pressure, t, pressure);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lag's ODE by RK4 on a fine grid, for an input linear between samples.
    fn reference(tau: f64, t: &[f64], u: &[f64]) -> Vec<f64> {
        let mut y = u[0];
        let mut out = vec![y];
        for i in 1..t.len() {
            let n = 2000;
            let h = (t[i] - t[i - 1]) / n as f64;
            let uu = |s: f64| u[i - 1] + (u[i] - u[i - 1]) * (s - t[i - 1]) / (t[i] - t[i - 1]);
            for k in 0..n {
                let s = t[i - 1] + k as f64 * h;
                let f = |s: f64, y: f64| (uu(s) - y) / tau;
                let k1 = f(s, y);
                let k2 = f(s + h / 2.0, y + h / 2.0 * k1);
                let k3 = f(s + h / 2.0, y + h / 2.0 * k2);
                let k4 = f(s + h, y + h * k3);
                y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            out.push(y);
        }
        out
    }

    #[test]
    fn the_step_is_the_lag_of_a_linear_input_exactly() {
        let t = [0.0, 0.05, 0.1, 0.13, 0.2, 0.31, 0.4];
        let u = [1.0, 2.0, 4.0, 3.5, 0.0, -1.0, 2.5];
        for tau in [0.01, 0.15, 3.0] {
            let mut y = u;
            Lag::apply(tau, &t, &mut y);
            let r = reference(tau, &t, &u);
            for (a, b) in y.iter().zip(&r) {
                assert!((a - b).abs() < 1e-9, "tau {tau}: {y:?} vs {r:?}");
            }
        }
        let mut y = u;
        Lag::apply(0.0, &t, &mut y);
        assert_eq!(y, u);
        // a ramp of slope 20 read 0.15 s late once settled
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.05).collect();
        let mut y: Vec<f64> = t.iter().map(|t| 20.0 * t).collect();
        Lag::apply(0.15, &t, &mut y);
        assert!((y[199] - 20.0 * (t[199] - 0.15)).abs() < 1e-9);
    }

    #[test]
    fn rows_carry_the_derivatives_in_the_input_and_in_tau() {
        let t = [0.0, 0.05, 0.1, 0.13, 0.2, 0.31, 0.4];
        // u = a * g(t) + a^2: derivative in a is g + 2a
        let g = [1.0, 2.0, 4.0, 3.5, 0.0, -1.0, 2.5];
        let run = |a: f64, tau: f64| {
            let mut lag = LagRows::new(tau, Some(1), 2.0, 2);
            g.iter()
                .zip(&t)
                .map(|(g, t)| {
                    let mut row = [g + 2.0 * a, 0.0];
                    let y = lag.step(*t, a * g + a * a, &mut row);
                    (y, row)
                })
                .collect::<Vec<_>>()
        };
        let (a, tau) = (0.7, 0.12);
        let at = run(a, tau);
        let h = 1e-6;
        let (ap, am) = (run(a + h, tau), run(a - h, tau));
        // the row's tau entry is per x with tau = 2 x
        let (tp, tm) = (run(a, tau + 2.0 * h), run(a, tau - 2.0 * h));
        for i in 0..t.len() {
            let da = (ap[i].0 - am[i].0) / (2.0 * h);
            let dx = (tp[i].0 - tm[i].0) / (2.0 * h);
            assert!(
                (at[i].1[0] - da).abs() < 1e-7,
                "{i}: {} vs {da}",
                at[i].1[0]
            );
            assert!(
                (at[i].1[1] - dx).abs() < 1e-7,
                "{i}: {} vs {dx}",
                at[i].1[1]
            );
        }
        // at tau = 0 the derivative in tau is the one-sided limit
        let zero = run(a, 0.0);
        let up = run(a, 2e-7);
        for i in 1..t.len() {
            let dx = (up[i].0 - zero[i].0) / 1e-7;
            assert!((zero[i].1[1] - dx).abs() < 1e-5 * dx.abs().max(1.0), "{i}");
        }
    }
}
