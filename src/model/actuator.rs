//! The quasi-static actuator (PHYSICS.md section 4, the paper's eq. 6).
//!
//! Baseline, gauge form of eq. 6: `F_static(d) = A_pa (P_t0 V_t / (V_t + A_pa d) - P0)`.
//! With the effects of section 6:
//! - `dead-volume` `V_d`: on opening, `P_eq = (P_t0 V_t + P0 V_d) / (V_t + V_d)`, then one
//!   gas volume `V = V_t + V_d + A_pa d`;
//! - `polytropic` `n`: `P V^n = P_eq (V_t + V_d)^n`;
//! - `leak` `tau`: `dP/dt = (n / V) (qdot - P dV/dt)`, `qdot = -(P - P0) V_t / tau`
//!   (before the valve opens the tank alone leaks, `dP_t/dt = -(P_t - P0) / tau`);
//! - `actuator-leak` `tau_a`: the piston seal leaks while the valve is open, from the
//!   joined volume, `qdot = -(P - P0) V_t / tau_a` beside the tank's; before the valve
//!   opens the actuator holds `P0` and the tank keeps its gas, so with both leaks
//!   `qdot = -(P - P0) V_t (1 / tau + 1 / tau_a)` once open;
//! - `seal-friction` `F_c`, `viscous-friction` `c_v`:
//!   `F = (P - P0) A_pa - F_c sgn(dd/dt) - c_v dd/dt`.
//!
//! SI throughout: m, m^2, m^3, Pa (absolute unless called gauge), N, s.

use crate::dataset::Kind;
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::segment::motion::Motion;
use crate::units::{KPA, ML, MM};
use crate::{Error, Result};

/// The actuator model's parameters, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorModel {
    /// tank volume V_t, m^3
    pub v_t: f64,
    /// piston area A_pa, m^2
    pub area: f64,
    /// dead volume V_d, m^3 (0 without `dead-volume`)
    pub v_d: f64,
    /// polytropic index n (1 without `polytropic`)
    pub n: f64,
    /// seal friction F_c, N (0 without `seal-friction`)
    pub f_c: f64,
    /// viscous friction c_v, N*s/m (0 without `viscous-friction`)
    pub c_v: f64,
    /// tank leak time constant tau, s (infinite without `leak`)
    pub tau: f64,
    /// actuator (piston-seal) leak time constant tau_a, s, acting only while the valve is
    /// open (infinite without `actuator-leak`)
    pub tau_a: f64,
    /// ambient pressure P0, Pa absolute
    pub p0: f64,
    /// the tank pressure before opening that [`ActuatorModel::force_static`] uses, Pa gauge
    pub p_t0_gauge: f64,
    /// the effects included
    pub effects: Vec<Effect>,
}

/// Area of a bore of diameter `bore` (m), m^2.
pub fn bore_area(bore: f64) -> f64 {
    std::f64::consts::PI * 0.25 * bore * bore
}

impl ActuatorModel {
    /// The baseline model: tank `v_t` (m^3), bore `bore` (m), ambient `p0` (Pa), tank
    /// pressure `p_t0_gauge` (Pa gauge).
    pub fn baseline(v_t: f64, bore: f64, p0: f64, p_t0_gauge: f64) -> ActuatorModel {
        ActuatorModel {
            v_t,
            area: bore_area(bore),
            v_d: 0.0,
            n: 1.0,
            f_c: 0.0,
            c_v: 0.0,
            tau: f64::INFINITY,
            tau_a: f64::INFINITY,
            p0,
            p_t0_gauge,
            effects: vec![],
        }
    }

    /// Load from an actuator model file. The tank pressure [`force_static`](Self::force_static)
    /// uses is the mean of the fitted per-log initial pressures (change it with
    /// [`at_pressure`](Self::at_pressure)).
    pub fn from_model_file(m: &ModelFile) -> Result<ActuatorModel> {
        let bad = |message: String| Error::ModelFile {
            path: format!("actuator model v{:04}", m.version).into(),
            message,
        };
        if m.kind != Kind::Actuator {
            return Err(bad(format!(
                "expected an actuator model file, found a {} one",
                m.kind.name()
            )));
        }
        let get = |name: &str| {
            m.value(name)
                .ok_or_else(|| bad(format!("the parameter `{name}` is missing")))
        };
        let v_t = get("V_t")? * ML;
        let bore = get("bore")? * MM;
        let p0 = m.rig.ambient.pressure_kpa * KPA;
        let p_t0: Vec<f64> = m
            .nuisance
            .iter()
            .filter(|(k, _)| k.ends_with(":P_t0"))
            .map(|(_, p)| p.value * KPA)
            .collect();
        let p_t0_gauge = if p_t0.is_empty() {
            200.0 * KPA
        } else {
            p_t0.iter().sum::<f64>() / p_t0.len() as f64
        };
        let mut a = ActuatorModel::baseline(v_t, bore, p0, p_t0_gauge);
        a.effects = m.effects.clone();
        // each effect's parameters in SI, read by their catalogue names
        for &e in &m.effects {
            let specs = e.params(Kind::Actuator);
            let si = |i: usize| Ok(get(specs[i].name)? * specs[i].to_si);
            if !a.set_effect(e, si)? {
                return Err(bad(format!("effect `{e}` does not apply to the actuator")));
            }
        }
        let positive = a.v_t > 0.0 && a.area > 0.0 && a.v_t + a.v_d > 0.0 && a.n > 0.0;
        if !(positive && a.tau > 0.0 && a.tau_a > 0.0) {
            return Err(bad("the parameters are outside the physical range (V_t, bore, n, tau, tau_a must be positive)".into()));
        }
        Ok(a)
    }

    /// Set effect `e`'s fields from its parameters in SI, `si(i)` the `i`-th of the
    /// effect's row for the actuator ([`Effect::params`]): seal friction `F_c`, viscous
    /// friction `c_v`, dead volume `V_d`, polytropic index `n`, the leaks' `tau` and
    /// `tau_a`; the readings' offset and lag set nothing here. The one map from an
    /// effect's parameters to the model, for the fit (its solver vector through each
    /// row's transform) and for the model file alike. Ok(false) for an effect that does
    /// not apply to the actuator.
    pub fn set_effect<E>(
        &mut self,
        e: Effect,
        si: impl Fn(usize) -> std::result::Result<f64, E>,
    ) -> std::result::Result<bool, E> {
        match e {
            Effect::SealFriction => self.f_c = si(0)?,
            Effect::ViscousFriction => self.c_v = si(0)?,
            Effect::DeadVolume => self.v_d = si(0)?,
            Effect::Polytropic => self.n = si(0)?,
            Effect::Leak => self.tau = si(0)?,
            Effect::ActuatorLeak => self.tau_a = si(0)?,
            // the readings' offsets (`model::offset`) and lags (`model::lag`), not the
            // actuator's force
            Effect::LoadCellOffset | Effect::SensorLag => {}
            Effect::ValveCracking
            | Effect::ValveDelay
            | Effect::PressureDependence
            | Effect::LineResonance => return Ok(false),
        }
        Ok(true)
    }

    /// The same model at another tank pressure before opening (Pa gauge).
    pub fn at_pressure(mut self, p_t0_gauge: f64) -> ActuatorModel {
        self.p_t0_gauge = p_t0_gauge;
        self
    }

    /// Gas volume when the actuator is at `d`: `V_t + V_d + A_pa d`, m^3.
    pub fn volume(&self, d: f64) -> f64 {
        self.v_t + self.v_d + self.area * d
    }

    /// Absolute pressure right after opening at d = 0 from a tank at `p_t0` (absolute):
    /// `P_eq = (P_t0 V_t + P0 V_d) / (V_t + V_d)`.
    pub fn p_eq(&self, p_t0: f64) -> f64 {
        (p_t0 * self.v_t + self.p0 * self.v_d) / (self.v_t + self.v_d)
    }

    /// Quasi-static absolute pressure at `d` from a tank at `p_t0` (absolute), no leak:
    /// `P_eq ((V_t + V_d) / V(d))^n`.
    pub fn pressure_static(&self, d: f64, p_t0: f64) -> f64 {
        self.p_eq(p_t0) * ((self.v_t + self.v_d) / self.volume(d)).powf(self.n)
    }

    /// `F_static(d)`, N, at the model's tank pressure (eq. 6 with the static effects,
    /// friction and leak excluded).
    pub fn force_static(&self, d: f64) -> f64 {
        self.force_static_at(d, self.p_t0_gauge)
    }

    /// `F_static(d)`, N, from a tank at `p_t0_gauge` (Pa gauge) before opening.
    pub fn force_static_at(&self, d: f64, p_t0_gauge: f64) -> f64 {
        self.area * (self.pressure_static(d, self.p0 + p_t0_gauge) - self.p0)
    }

    /// `dF_static/dd`, N/m: `-n A_pa^2 P(d) / V(d)`, at the model's tank pressure.
    pub fn dforce_dd(&self, d: f64) -> f64 {
        self.dforce_dd_at(d, self.p_t0_gauge)
    }

    /// `dF_static/dd`, N/m, from a tank at `p_t0_gauge` (Pa gauge) before opening.
    pub fn dforce_dd_at(&self, d: f64, p_t0_gauge: f64) -> f64 {
        let p = self.pressure_static(d, self.p0 + p_t0_gauge);
        -self.n * self.area * self.area * p / self.volume(d)
    }

    /// Simulate one actuator log: the force (pushing positive, N) and the tank pressure
    /// (gauge, Pa) at each sample. `edge` is the index of the first sample with the valve
    /// open, `p_t0_gauge` the tank pressure at that instant before equalising (Pa gauge),
    /// `motion` the speed and direction of `d` in the segmentation's one sign convention ([`Motion`]; the force takes
    /// [`Motion::extension_dir`] and [`Motion::extension_speed`]).
    pub fn simulate(
        &self,
        t: &[f64],
        d: &[f64],
        edge: usize,
        p_t0_gauge: f64,
        motion: &Motion,
    ) -> (Vec<f64>, Vec<f64>) {
        let n = t.len();
        let mut force = Vec::with_capacity(n);
        let mut pressure = Vec::with_capacity(n);
        let p_t0 = self.p0 + p_t0_gauge;
        let t_open = t.get(edge).copied().unwrap_or(f64::INFINITY);
        let leak = self.tau.is_finite();
        // once open, the tank's leak and the seal's drain the joined volume together
        let tau_open = self.tau_open();
        let open_leak = tau_open.is_finite();
        let friction =
            |i: usize| self.f_c * motion.extension_dir(i) + self.c_v * motion.extension_speed(i);
        for i in 0..edge.min(n) {
            let g = if leak {
                p_t0_gauge * ((t_open - t[i]) / self.tau).exp()
            } else {
                p_t0_gauge
            };
            pressure.push(g);
            force.push(-friction(i));
        }
        if edge >= n {
            return (force, pressure);
        }
        let v0 = self.v_t + self.v_d;
        // pressure at the opening, referred to d = 0, then carried along the measured d
        let mut p = self.p_eq(p_t0) * (v0 / self.volume(d[edge])).powf(self.n);
        for i in edge..n {
            if i > edge && open_leak {
                p = self.leak_step(p, tau_open, t[i - 1], t[i], d[i - 1], d[i]);
            } else if i > edge {
                p *= (self.volume(d[i - 1]) / self.volume(d[i])).powf(self.n);
            }
            pressure.push(p - self.p0);
            force.push((p - self.p0) * self.area - friction(i));
        }
        (force, pressure)
    }

    /// The time constant of the leaks while the valve is open, s: `tau` and `tau_a` in
    /// parallel, `1 / (1 / tau + 1 / tau_a)` (`tau` itself without `actuator-leak`;
    /// infinite without either).
    pub fn tau_open(&self) -> f64 {
        if self.tau_a.is_infinite() {
            self.tau
        } else if self.tau.is_infinite() {
            self.tau_a
        } else {
            1.0 / (1.0 / self.tau + 1.0 / self.tau_a)
        }
    }

    /// One sample interval of `dP/dt = (n / V)(-(P - P0) V_t / tau - P dV/dt)` with `d`
    /// linear in time over the interval (RK4 on `Q = P V^n`, which only the leak changes),
    /// `tau` the open valve's leak time constant ([`ActuatorModel::tau_open`]).
    fn leak_step(&self, p: f64, tau: f64, t0: f64, t1: f64, d0: f64, d1: f64) -> f64 {
        let h_all = t1 - t0;
        if h_all <= 0.0 {
            return p * (self.volume(d0) / self.volume(d1)).powf(self.n);
        }
        let vol = |s: f64| self.volume(d0 + (d1 - d0) * s / h_all);
        let dq = |s: f64, q: f64| {
            let v = vol(s);
            let pp = q / v.powf(self.n);
            -self.n * (pp - self.p0) * self.v_t * v.powf(self.n - 1.0) / tau
        };
        let steps = ((h_all / (0.05 * tau)).ceil() as usize).clamp(1, 1000);
        let h = h_all / steps as f64;
        let mut q = p * vol(0.0).powf(self.n);
        for k in 0..steps {
            let s = k as f64 * h;
            let k1 = dq(s, q);
            let k2 = dq(s + 0.5 * h, q + 0.5 * h * k1);
            let k3 = dq(s + 0.5 * h, q + 0.5 * h * k2);
            let k4 = dq(s + h, q + h * k3);
            q += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        q / vol(h_all).powf(self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nominal() -> ActuatorModel {
        ActuatorModel::baseline(200.0 * ML, 32.5 * MM, 101_325.0, 200.0 * KPA)
    }

    #[test]
    fn baseline_is_the_papers_eq_6_in_gauge_form() {
        let a = nominal();
        for d in [0.0, 0.03, 0.1] {
            let p_t0 = 101_325.0 + 200e3;
            let eq6 = a.area * (p_t0 * a.v_t / (a.v_t + a.area * d) - a.p0);
            assert!((a.force_static(d) - eq6).abs() < 1e-9 * eq6.abs(), "{d}");
        }
    }

    #[test]
    fn the_slope_matches_a_central_difference() {
        let mut a = nominal();
        a.v_d = 8.0 * ML;
        a.n = 1.15;
        for d in [0.0, 0.05, 0.09] {
            let h = 1e-6;
            let fd = (a.force_static(d + h) - a.force_static(d - h)) / (2.0 * h);
            assert!(
                (a.dforce_dd(d) - fd).abs() < 1e-6 * fd.abs(),
                "{d}: {} vs {fd}",
                a.dforce_dd(d)
            );
        }
    }

    #[test]
    fn the_leak_integrator_agrees_with_the_closed_form_at_rest_and_without_leak() {
        let mut a = nominal();
        a.tau = 120.0;
        // at rest the combined volume decays with time constant tau V / V_t (n = 1)
        let p = a.leak_step(a.p0 + 150e3, a.tau, 0.0, 10.0, 0.0, 0.0);
        let want = 150e3 * (-10.0 / 120.0_f64).exp();
        assert!(
            ((p - a.p0) - want).abs() < 1e-6 * want,
            "{} vs {want}",
            p - a.p0
        );
        // a very long tau is Boyle's law
        a.tau = 1e12;
        a.n = 1.2;
        let p = a.leak_step(a.p0 + 150e3, a.tau, 0.0, 1.0, 0.0, 0.05);
        let want = (a.p0 + 150e3) * (a.volume(0.0) / a.volume(0.05)).powf(1.2);
        assert!((p - want).abs() < 1e-6 * want);
    }

    #[test]
    fn the_seal_leak_holds_the_closed_tank_and_drains_the_open_one() {
        // a log at rest: 1 s shut, then open at d = 0
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let d = vec![0.0; t.len()];
        let m = crate::segment::motion::motion(&t, &d);
        let (edge, g) = (100, 150e3);
        let mut seal = nominal();
        seal.tau_a = 40.0;
        let (_, p) = seal.simulate(&t, &d, edge, g, &m);
        assert!(p[..edge].iter().all(|&x| x == g), "the closed tank holds");
        // open at rest, n = 1: the joined volume V_t decays with tau_a
        let want = g * (-(t[199] - t[edge]) / 40.0).exp();
        assert!((p[199] - want).abs() < 1e-6 * want, "{} vs {want}", p[199]);
        // the tank's leak, the same tau, empties the closed tank and then drains alike
        let mut tank = nominal();
        tank.tau = 40.0;
        let (_, q) = tank.simulate(&t, &d, edge, g, &m);
        assert!(
            q[0] > g * 1.02,
            "before the opening the tank held more: {}",
            q[0]
        );
        assert!((q[199] - p[199]).abs() < 1e-6 * want);
        // both at once: the rates add once open
        let mut both = seal.clone();
        both.tau = 40.0;
        assert!((both.tau_open() - 20.0).abs() < 1e-12);
    }

    #[test]
    fn motion_sees_a_ramp_and_not_a_hold() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        let d: Vec<f64> = t
            .iter()
            .map(|&t| if t < 0.5 { 0.0 } else { 0.01 * (t - 0.5) })
            .collect();
        let m = crate::segment::motion::motion(&t, &d);
        assert_eq!(m.extension_dir(10), 0.0);
        assert_eq!(m.extension_dir(90), 1.0);
        assert!((m.extension_speed(90) - 0.01).abs() < 1e-9);
    }
}
