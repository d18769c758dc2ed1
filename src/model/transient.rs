//! The valve-step force transient (PHYSICS.md section 5, the paper's eqs. 7-8).
//!
//! `k1 delta'' + k2 delta' + k3 delta = s_v(t)`, `delta(t < t_c) = 0`, with the step
//! `s_v` at the valve command `t_c`, and `F_pa(t, d) = F_static(d) delta(t)`. The model
//! is kept as `omega_n = sqrt(k3 / k1)`, `zeta = k2 / (2 sqrt(k1 k3))` and `k3`, which
//! people read more easily; [`TransientModel::k1`] and [`TransientModel::k2`] give the
//! paper's coefficients. Effects (section 6):
//! - `valve-delay` `tau_d`: the step acts at `t_c + tau_d`;
//! - `pressure-dependence` `beta`: `omega_n = omega_n,ref (P_t0,gauge / 200 kPa)^beta`,
//!   zeta and k3 fixed;
//! - `line-resonance` `f_r`, `zeta_r`: the measured force is `H(s) delta`,
//!   `H = w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)`, `w_r = 2 pi f_r`.
//!
//! The response is sampled exactly: the linear system is discretised with the matrix
//! exponential over each sample interval (zero-order hold on the step, which is exact
//! for a step), and the first interval is split at the step instant, which may fall
//! between samples.

use crate::dataset::Kind;
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::units::KPA;
use crate::{Error, Result};

/// The reference gauge pressure of `pressure-dependence`, Pa.
pub const P_REF: f64 = 200.0 * KPA;

/// The transient model, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct TransientModel {
    /// natural frequency omega_n = sqrt(k3 / k1) at [`P_REF`], rad/s
    pub omega_n: f64,
    /// damping ratio zeta = k2 / (2 sqrt(k1 k3))
    pub zeta: f64,
    /// k3: the steady state is `delta = 1 / k3`
    pub k3: f64,
    /// valve delay tau_d, s (0 without `valve-delay`)
    pub tau_d: f64,
    /// pressure exponent beta (0 without `pressure-dependence`)
    pub beta: f64,
    /// line resonance (f_r Hz, zeta_r), None without `line-resonance`
    pub line: Option<(f64, f64)>,
    /// the effects included
    pub effects: Vec<Effect>,
}

impl TransientModel {
    /// The baseline second-order model.
    pub fn baseline(omega_n: f64, zeta: f64, k3: f64) -> TransientModel {
        TransientModel {
            omega_n,
            zeta,
            k3,
            tau_d: 0.0,
            beta: 0.0,
            line: None,
            effects: vec![],
        }
    }

    /// From the paper's coefficients.
    pub fn from_k(k1: f64, k2: f64, k3: f64) -> TransientModel {
        Self::baseline((k3 / k1).sqrt(), k2 / (2.0 * (k1 * k3).sqrt()), k3)
    }

    /// k1 = k3 / omega_n^2, s^2.
    pub fn k1(&self) -> f64 {
        self.k3 / (self.omega_n * self.omega_n)
    }

    /// k2 = 2 zeta k3 / omega_n, s.
    pub fn k2(&self) -> f64 {
        2.0 * self.zeta * self.k3 / self.omega_n
    }

    /// Load from a transient model file (parameters `k1` s^2, `k2` s, `k3`, and the
    /// effects' `tau_d` ms, `beta`, `f_r` Hz, `zeta_r`).
    pub fn from_model_file(m: &ModelFile) -> Result<TransientModel> {
        let bad = |message: String| Error::ModelFile {
            path: format!("transient model v{:04}", m.version).into(),
            message,
        };
        if m.kind != Kind::Transient {
            return Err(bad(format!(
                "expected a transient model file, found a {} one",
                m.kind.name()
            )));
        }
        let get = |name: &str| {
            m.value(name)
                .ok_or_else(|| bad(format!("the parameter `{name}` is missing")))
        };
        let (k1, k2, k3) = (get("k1")?, get("k2")?, get("k3")?);
        if !(k1 > 0.0 && k2 > 0.0 && k3 > 0.0) {
            return Err(bad(format!(
                "k1, k2, k3 must be positive, found {k1}, {k2}, {k3}"
            )));
        }
        let mut t = TransientModel::from_k(k1, k2, k3);
        t.effects = m.effects.clone();
        // each effect's parameters in SI, read by their catalogue names
        for &e in &m.effects {
            let specs = e.params(Kind::Transient);
            let si = |i: usize| Ok(get(specs[i].name)? * specs[i].to_si);
            if !t.set_effect(e, si)? {
                return Err(bad(format!("effect `{e}` does not apply to the transient")));
            }
        }
        Ok(t)
    }

    /// Set effect `e`'s fields from its parameters in SI, `si(i)` the `i`-th of the
    /// effect's row for the transient ([`Effect::params`]): the valve delay `tau_d`, the
    /// pressure dependence `beta`, the line's `f_r` and `zeta_r`; the reading's offset
    /// and lag set nothing here. The one map from an effect's parameters to the model,
    /// for the fit (its solver vector through each row's transform) and for the model
    /// file alike. Ok(false) for an effect that does not apply to the transient.
    pub fn set_effect<E>(
        &mut self,
        e: Effect,
        si: impl Fn(usize) -> std::result::Result<f64, E>,
    ) -> std::result::Result<bool, E> {
        match e {
            Effect::ValveDelay => self.tau_d = si(0)?,
            Effect::PressureDependence => self.beta = si(0)?,
            Effect::LineResonance => self.line = Some((si(0)?, si(1)?)),
            // the reading's offset and lag (`model::offset`, `model::lag`), not the
            // transient's dynamics
            Effect::LoadCellOffset | Effect::SensorLag => {}
            Effect::SealFriction
            | Effect::ViscousFriction
            | Effect::DeadVolume
            | Effect::ValveCracking
            | Effect::Polytropic
            | Effect::Leak
            | Effect::ActuatorLeak => return Ok(false),
        }
        Ok(true)
    }

    /// omega_n at a tank pressure (Pa gauge); omega_n,ref when beta = 0.
    pub fn omega_at(&self, p_t0_gauge: f64) -> f64 {
        if self.beta == 0.0 {
            self.omega_n
        } else {
            self.omega_n * (p_t0_gauge / P_REF).powf(self.beta)
        }
    }

    /// The state-space form `x' = A x + B u`, `y = x[out]` at a tank pressure (Pa gauge):
    /// states `[delta, delta']`, then `[m, m']` of the line filter when present.
    pub fn state_space(&self, p_t0_gauge: f64) -> (Mat, Vec<f64>, usize) {
        let w = self.omega_at(p_t0_gauge);
        let z = self.zeta;
        match self.line {
            None => {
                let a = Mat::from_rows(2, &[0.0, 1.0, -w * w, -2.0 * z * w]);
                (a, vec![0.0, w * w / self.k3], 0)
            }
            Some((f_r, zeta_r)) => {
                let wr = 2.0 * std::f64::consts::PI * f_r;
                #[rustfmt::skip]
                let a = Mat::from_rows(4, &[
                    0.0, 1.0, 0.0, 0.0,
                    -w * w, -2.0 * z * w, 0.0, 0.0,
                    0.0, 0.0, 0.0, 1.0,
                    wr * wr, 0.0, -wr * wr, -2.0 * zeta_r * wr,
                ]);
                (a, vec![0.0, w * w / self.k3, 0.0, 0.0], 2)
            }
        }
    }

    /// The modelled `delta` (or the measured, filtered `H delta` with line resonance) at
    /// each time `t` (ascending, s) for a valve command at `t_c` (s) and a tank pressure
    /// `p_t0_gauge` (Pa gauge). Exact at every sample, whatever the spacing.
    pub fn response(&self, t: &[f64], t_c: f64, p_t0_gauge: f64) -> Vec<f64> {
        let t_s = t_c + self.tau_d;
        let (a, b, out) = self.state_space(p_t0_gauge);
        let n = b.len();
        let mut y = Vec::with_capacity(t.len());
        // state on the stack (at most 4 states); None until the step has acted
        let mut x: Option<[f64; 4]> = None;
        let mut cache: Option<(f64, Mat, Vec<f64>)> = None;
        let mut t_prev = t_s;
        for &tk in t {
            if tk < t_s {
                y.push(0.0);
                continue;
            }
            let h = tk - t_prev;
            let mut next = [0.0; 4];
            match x {
                // the first sample after the step: from rest, input on for tk - t_s
                None => next[..n].copy_from_slice(&discretise(&a, &b, h).1),
                Some(x0) => {
                    // a step that differs by rounding from the cached one (1 ppm of the
                    // interval, far below any clock's jitter) reuses its discretisation
                    let fresh = cache.as_ref().is_none_or(|(hc, _, _)| !same_step(*hc, h));
                    if fresh {
                        let (phi, gam) = discretise(&a, &b, h);
                        cache = Some((h, phi, gam));
                    }
                    let (_, phi, gam) = cache.as_ref().expect("set above");
                    for i in 0..n {
                        let row = &phi.a[i * n..(i + 1) * n];
                        next[i] =
                            gam[i] + row.iter().zip(&x0[..n]).map(|(p, v)| p * v).sum::<f64>();
                    }
                }
            }
            y.push(next[out]);
            x = Some(next);
            t_prev = tk;
        }
        y
    }
}

/// A step-by-step evaluator at a fixed sample time: `x[k+1] = Phi x[k] + Gamma u[k]`
/// with the exact (zero-order-hold) discretisation of the model's state space.
#[derive(Debug, Clone)]
pub struct StepEvaluator {
    phi: Mat,
    gamma: Vec<f64>,
    out: usize,
    x: Vec<f64>,
}

impl StepEvaluator {
    /// An evaluator at rest for `model` at a tank pressure (Pa gauge), sample time `dt` (s).
    /// The valve delay is not applied here: feed the valve input delayed by `tau_d`.
    pub fn new(model: &TransientModel, p_t0_gauge: f64, dt: f64) -> StepEvaluator {
        let (a, b, out) = model.state_space(p_t0_gauge);
        let (phi, gamma) = discretise(&a, &b, dt);
        StepEvaluator {
            phi,
            gamma,
            out,
            x: vec![0.0; b.len()],
        }
    }

    /// Hold the input `u` (0 or 1) over one sample interval; returns delta at its end.
    pub fn step(&mut self, u: f64) -> f64 {
        let mut xn = self.phi.mul_vec(&self.x);
        xn.iter_mut()
            .zip(&self.gamma)
            .for_each(|(v, g)| *v += g * u);
        self.x = xn;
        self.x[self.out]
    }

    /// The current output delta.
    pub fn delta(&self) -> f64 {
        self.x[self.out]
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.x.iter_mut().for_each(|v| *v = 0.0);
    }
}

/// A small dense square matrix, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Mat {
    n: usize,
    a: Vec<f64>,
}

impl Mat {
    /// An n x n matrix from its rows, concatenated.
    pub fn from_rows(n: usize, rows: &[f64]) -> Mat {
        assert_eq!(rows.len(), n * n, "matrix size");
        Mat {
            n,
            a: rows.to_vec(),
        }
    }
    fn zeros(n: usize) -> Mat {
        Mat {
            n,
            a: vec![0.0; n * n],
        }
    }
    fn eye(n: usize) -> Mat {
        let mut m = Mat::zeros(n);
        (0..n).for_each(|i| m.a[i * n + i] = 1.0);
        m
    }
    /// Element (i, j).
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.a[i * self.n + j]
    }
    fn mul(&self, o: &Mat) -> Mat {
        let n = self.n;
        let mut m = Mat::zeros(n);
        for i in 0..n {
            for k in 0..n {
                let v = self.a[i * n + k];
                if v != 0.0 {
                    for j in 0..n {
                        m.a[i * n + j] += v * o.a[k * n + j];
                    }
                }
            }
        }
        m
    }
    /// Matrix times vector.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n)
            .map(|i| (0..self.n).map(|j| self.a[i * self.n + j] * x[j]).sum())
            .collect()
    }
    /// exp(self) by scaling and squaring with a Taylor series (exact to rounding for the
    /// small, well-conditioned systems here).
    pub fn expm(&self) -> Mat {
        let norm = (0..self.n)
            .map(|i| (0..self.n).map(|j| self.at(i, j).abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let s = if norm > 0.5 {
            (norm / 0.5).log2().ceil() as i32
        } else {
            0
        };
        let scale = 0.5f64.powi(s);
        let x = Mat {
            n: self.n,
            a: self.a.iter().map(|v| v * scale).collect(),
        };
        let mut term = Mat::eye(self.n);
        let mut sum = Mat::eye(self.n);
        for k in 1..=18 {
            term = term.mul(&x);
            term.a.iter_mut().for_each(|v| *v /= k as f64);
            sum.a.iter_mut().zip(&term.a).for_each(|(s, t)| *s += t);
        }
        for _ in 0..s {
            sum = sum.mul(&sum);
        }
        sum
    }
}

/// Whether step `h` reuses the discretisation of step `cached`: unless `|cached - h| >
/// 1e-6 |h|` (1 ppm of the interval, far below any clock's jitter).
pub fn same_step(cached: f64, h: f64) -> bool {
    !((cached - h).abs() > 1e-6 * h.abs().max(1e-12))
}

/// `Phi = e^{A h}` and `Gamma = int_0^h e^{A s} ds B`, from the exponential of the
/// augmented matrix `[[A, B], [0, 0]] h`.
pub fn discretise(a: &Mat, b: &[f64], h: f64) -> (Mat, Vec<f64>) {
    let n = a.n;
    let mut m = Mat::zeros(n + 1);
    for i in 0..n {
        for j in 0..n {
            m.a[i * (n + 1) + j] = a.at(i, j) * h;
        }
        m.a[i * (n + 1) + n] = b[i] * h;
    }
    let e = m.expm();
    let phi = Mat {
        n,
        a: (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| e.at(i, j))
            .collect(),
    };
    let gamma = (0..n).map(|i| e.at(i, n)).collect();
    (phi, gamma)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook underdamped step response of the baseline, `1/k3 (1 - ...)`.
    fn closed_form(w: f64, z: f64, k3: f64, tau: f64) -> f64 {
        let wd = w * (1.0 - z * z).sqrt();
        (1.0 - (-z * w * tau).exp()
            * ((wd * tau).cos() + z / (1.0 - z * z).sqrt() * (wd * tau).sin()))
            / k3
    }

    #[test]
    fn sampled_response_is_the_closed_form_with_a_step_between_samples() {
        let m = TransientModel::baseline(2.0 * std::f64::consts::PI * 10.0, 0.7, 1.1);
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 2e-4).collect();
        let t_c = 0.050_037; // between samples
        let y = m.response(&t, t_c, P_REF);
        for (tk, yk) in t.iter().zip(&y) {
            let want = if *tk < t_c {
                0.0
            } else {
                closed_form(m.omega_n, 0.7, 1.1, tk - t_c)
            };
            assert!((yk - want).abs() < 1e-10, "{tk}: {yk} vs {want}");
        }
    }

    #[test]
    fn k_coefficients_round_trip() {
        let m = TransientModel::baseline(60.0, 0.65, 1.02);
        let b = TransientModel::from_k(m.k1(), m.k2(), m.k3);
        assert!((b.omega_n - 60.0).abs() < 1e-12 && (b.zeta - 0.65).abs() < 1e-12);
    }

    #[test]
    fn the_step_evaluator_matches_the_response_and_the_line_filter_settles_to_one() {
        let mut m = TransientModel::baseline(63.0, 0.7, 1.0);
        m.line = Some((40.0, 0.06));
        let dt = 1e-4;
        let t: Vec<f64> = (0..5000).map(|i| i as f64 * dt).collect();
        let y = m.response(&t, 0.0, P_REF);
        let mut ev = StepEvaluator::new(&m, P_REF, dt);
        assert_eq!(ev.delta(), 0.0);
        for k in 1..t.len() {
            let v = ev.step(1.0);
            assert!((v - y[k]).abs() < 1e-10, "{k}");
        }
        assert!((y[4999] - 1.0).abs() < 1e-3, "{}", y[4999]);
    }

    #[test]
    fn expm_of_a_rotation() {
        let th = 1.3;
        let e = Mat::from_rows(2, &[0.0, -th, th, 0.0]).expm();
        assert!((e.at(0, 0) - th.cos()).abs() < 1e-14 && (e.at(1, 0) - th.sin()).abs() < 1e-14);
    }
}
