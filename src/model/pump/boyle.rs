//! The Boyle-law check-valve pump model of PHYSICS.md section 3, simulated over a whole
//! log from its first tank-pressure reading, with measured `d(t)` and `t` as inputs.
//!
//! State: the chamber invariant `K = P V(d)^n` (closed chamber), the absolute tank
//! pressure `P_t`, and whether the check valve is open.
//! - compression, valve closed: `P = K / V(d)^n`; the valve opens at `P = P_t + dP_c`;
//! - valve open: chamber and tank move together, `P = P_t + dP_c`; eliminating `qdot_t`
//!   from the chamber equation (index n) and the isothermal tank gives
//!   `dP/dV = -n P / (n V_t + V)`, so `P (n V_t + V)^n` is constant along the stroke
//!   (for n = 1: `P (V + V_t)`), integrated exactly between samples; the leak enters as
//!   `dP_t/dt = -(n V_t / (n V_t + V)) (P_t - P0) / tau` (operator splitting per step);
//! - extension: valve closed, `P V^n = K` until `P` falls to `P0`, then the intake
//!   holds `P = P0`; tank leak `dP_t/dt = -(P_t - P0)/tau` whenever it is not pumped into;
//! - force, compressive positive: `F = (P - P0) A(d) + F_c sgn(v) + c_v v`, `v = -dd/dt`.

use super::chamber::ChamberStart;
use super::geometry::Geometry;
use super::Regime;
use crate::model::dual::Real;
use crate::segment::strokes::Motion;

/// The physical parameters of the Boyle-law pump, SI, over any [`Real`]: `f64`, or dual
/// numbers whose simulation carries its sensitivities to the parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoyleParams<T = f64> {
    /// ambient absolute pressure P0, Pa
    pub p0: T,
    /// tank volume V_t, m^3
    pub v_t: T,
    /// geometry (bores, l1, l2, V_c)
    pub geometry: Geometry<T>,
    /// seal friction F_c, N
    pub f_c: T,
    /// viscous friction c_v, N*s/m
    pub c_v: T,
    /// check-valve cracking pressure dP_c, Pa
    pub dp_c: T,
    /// polytropic index n of the chamber gas
    pub n: T,
    /// tank leak rate 1/tau, 1/s (0: no leak)
    pub leak_rate: T,
}

impl BoyleParams {
    /// Set effect `e`'s fields from its parameters in SI, `si(i)` the `i`-th of the
    /// effect's row for the pump ([`crate::model::Effect::params`]): dead volume `V_c`,
    /// seal friction `F_c`, viscous friction `c_v`, cracking pressure `dP_c`, polytropic
    /// index `n`, and the leak's `tau` as its rate `1 / tau` (0 for an infinite or zero
    /// `tau`: no leak); the readings' offset and lag set nothing here. The one map from
    /// an effect's parameters to the model, for the fit (its solver vector through each
    /// row's transform) and for the model file alike. Ok(false) for an effect that does
    /// not apply to the pump.
    pub fn set_effect<E>(
        &mut self,
        e: crate::model::Effect,
        si: impl Fn(usize) -> std::result::Result<f64, E>,
    ) -> std::result::Result<bool, E> {
        use crate::model::Effect;
        match e {
            Effect::DeadVolume => self.geometry.v_c = si(0)?,
            Effect::SealFriction => self.f_c = si(0)?,
            Effect::ViscousFriction => self.c_v = si(0)?,
            Effect::ValveCracking => self.dp_c = si(0)?,
            Effect::Polytropic => self.n = si(0)?,
            Effect::Leak => {
                let tau = si(0)?;
                self.leak_rate = if tau.is_finite() && tau != 0.0 {
                    1.0 / tau
                } else {
                    0.0
                };
            }
            // the readings' offsets and lags, not the pump's physics
            Effect::LoadCellOffset | Effect::SensorLag => {}
            Effect::ActuatorLeak
            | Effect::ValveDelay
            | Effect::PressureDependence
            | Effect::LineResonance => return Ok(false),
        }
        Ok(true)
    }
}

/// A simulated log.
#[derive(Debug, Clone, Default)]
pub struct Simulation {
    /// force on the tester, compressive positive, N
    pub force: Vec<f64>,
    /// tank pressure, gauge, Pa
    pub p_tank: Vec<f64>,
    /// regime of each sample
    pub regime: Vec<Regime>,
    /// where the valve opened: (sample index after the opening, d at opening m, tank gauge Pa)
    pub knees: Vec<(usize, f64, f64)>,
}

#[derive(Debug, Clone, Copy)]
struct State<T> {
    k: T,
    pt: T,
    open: bool,
    last_dir: i8,
}

impl<T: Real> BoyleParams<T> {
    /// The chamber's gauge pressure at sample `i` from the model's force `f` (N) there:
    /// the force less the seal's and the viscous friction, over the active area `area`
    /// (m^2), `P_c = (F - F_c dir - c_v speed) / A` (PHYSICS.md section 3), Pa.
    pub fn chamber_gauge(&self, f: T, motion: &Motion, i: usize, area: T) -> T {
        let dir = f64::from(motion.dir.get(i).copied().unwrap_or(0));
        let speed = motion.speed.get(i).copied().unwrap_or(0.0);
        (f - self.f_c * dir - self.c_v * speed) / area
    }

    #[inline(always)]
    fn vn(&self, v: T) -> T {
        v.pow_n(self.n)
    }

    #[inline(always)]
    fn leak(&self, st: &mut State<T>, dt: T, weight: T) {
        if !self.leak_rate.is_zero() && dt.re() > 0.0 {
            st.pt = self.p0 + (st.pt - self.p0) * (-(weight * self.leak_rate) * dt).exp();
        }
    }

    /// Move the piston from chamber volume `v0` to `v1` (`vn1 = v1^n`) in `dt`, in
    /// direction `dir`; returns the chamber volume at which the valve opened. Where it
    /// opens, `P = K / V^n` meets `P_t + dP_c`: `V* = (K / (P_t + dP_c))^(1/n)`, located
    /// in closed form, so over dual numbers the event's own dependence on the parameters
    /// (the jump condition) comes with it.
    #[inline(always)]
    fn advance(&self, st: &mut State<T>, v0: T, v1: T, vn1: T, dt: f64, dir: i8) -> Option<T> {
        let one = T::cst(1.0);
        let mut knee = None;
        if dir == 1 && v1.re() < v0.re() {
            let mut v_from = v0;
            let mut dt_open = T::cst(dt);
            if !st.open {
                let pt_before = st.pt;
                self.leak(st, T::cst(dt), one);
                let thr = st.pt + self.dp_c;
                if (st.k / vn1).re() >= thr.re() {
                    let v_star = (st.k / thr).pow_n(one / self.n);
                    let v_star = v_star.clamp_r(v1, v0);
                    st.open = true;
                    knee = Some(v_star);
                    v_from = v_star;
                    dt_open = (v_star - v1) * dt / (v0 - v1).max_r(T::cst(1e-300));
                    // the tank leaks alone only until the valve opens; from there on the
                    // open-valve leak below takes over (leaking the whole step here as
                    // well counted dt_open twice: tau came out 5e-4 long at 20 Hz)
                    st.pt = pt_before;
                    self.leak(st, -(dt_open - dt), one);
                } else {
                    return None;
                }
            }
            // valve open: P (n V_t + V)^n is constant along the stroke
            let p = st.pt + self.dp_c;
            let nvt = self.n * self.v_t;
            let ratio = (nvt + v_from) / (nvt + v1);
            let p_new = p * ratio.pow_n(self.n);
            st.pt = p_new - self.dp_c;
            let w = nvt / (nvt + (v_from + v1) * 0.5);
            self.leak(st, dt_open, w);
            st.k = (st.pt + self.dp_c) * vn1;
        } else if st.open && dir != -1 {
            // at rest with the valve open the chamber follows the leaking tank
            let nvt = self.n * self.v_t;
            self.leak(st, T::cst(dt), nvt / (nvt + v1));
            st.k = (st.pt + self.dp_c) * vn1;
        } else {
            self.leak(st, T::cst(dt), one);
            if dir == -1 {
                st.open = false;
                if (st.k / vn1).re() < self.p0.re() {
                    st.k = self.p0 * vn1;
                }
            }
        }
        knee
    }

    /// [`BoyleParams::run`] for a log that may start inside a stroke, its chamber started
    /// as `chamber` says ([`ChamberStart`]). Over dual numbers the force and tank pressure
    /// it reports carry their derivatives with respect to the parameters and the initial
    /// tank pressure (`p_t0_gauge`), the start's own included (an intake state
    /// `P0 V(d_top)^n` moves with `n` and the geometry).
    pub fn run_from(
        &self,
        t: &[f64],
        d: &[f64],
        motion: &Motion,
        p_t0_gauge: T,
        chamber: ChamberStart,
        mut out: impl FnMut(usize, T, T, bool, i8, Option<f64>),
    ) {
        let n = t.len().min(d.len());
        if n == 0 {
            return;
        }
        let g = &self.geometry;
        let g_re = g.re();
        let mut rest = RestLevel::default();
        let mut d_at = |i: usize| rest.at(motion, i).unwrap_or(d[i]);
        let mut v_prev = g.volume(d_at(0));
        let pt = self.p0 + p_t0_gauge;
        let (k, open) = self.start_chamber(chamber, d_at(0), v_prev, pt);
        let mut st = State {
            k,
            pt,
            open,
            last_dir: 0,
        };
        for i in 0..n {
            let dir = motion.dir.get(i).copied().unwrap_or(0);
            let di = d_at(i);
            let v = g.volume(di);
            let vn = self.vn(v);
            let mut knee = None;
            if i > 0 {
                let dt = t[i] - t[i - 1];
                let turn = motion.turn(i);
                let prev = motion.dir.get(i - 1).copied().unwrap_or(0);
                let kv = match turn {
                    Some(dr) => {
                        let (l0, l1) = ((d[i - 1] - dr).abs(), (d[i] - dr).abs());
                        let f = if l0 + l1 > 0.0 { l0 / (l0 + l1) } else { 0.5 };
                        let vr = g.volume(dr);
                        let k = self.advance(&mut st, v_prev, vr, self.vn(vr), dt * f, prev);
                        self.advance(&mut st, vr, v, vn, dt * (1.0 - f), dir);
                        k
                    }
                    None => self.advance(&mut st, v_prev, v, vn, dt, dir),
                };
                knee = kv.map(|vk| g_re.d_of_volume(vk.re()));
            }
            if dir != 0 {
                st.last_dir = dir;
            }
            let p = st.k / vn;
            let speed = motion.speed.get(i).copied().unwrap_or(0.0);
            let f = (p - self.p0) * g.area(di) + self.f_c * f64::from(dir) + self.c_v * speed;
            out(i, f, st.pt - self.p0, st.open, st.last_dir, knee);
            v_prev = v;
        }
    }
}

impl BoyleParams {
    /// Simulate a log from its start: chamber at `P0` (the top of a stroke), tank at
    /// `p_t0_gauge` (Pa). `motion` gives direction, speed and reversals per sample.
    pub fn simulate(&self, t: &[f64], d: &[f64], motion: &Motion, p_t0_gauge: f64) -> Simulation {
        let n = t.len().min(d.len());
        let mut sim = Simulation {
            force: Vec::with_capacity(n),
            p_tank: Vec::with_capacity(n),
            regime: Vec::with_capacity(n),
            knees: vec![],
        };
        self.simulate_into(t, d, motion, p_t0_gauge, ChamberStart::AT_REST, &mut sim);
        sim
    }

    /// [`BoyleParams::simulate`] into a reused buffer, the chamber started as `chamber`
    /// says (see [`BoyleParams::run_from`]).
    pub fn simulate_into(
        &self,
        t: &[f64],
        d: &[f64],
        motion: &Motion,
        p_t0_gauge: f64,
        chamber: ChamberStart,
        sim: &mut Simulation,
    ) {
        sim.force.clear();
        sim.p_tank.clear();
        sim.regime.clear();
        sim.knees.clear();
        // one sample each: no doubling of a long log's columns as they fill
        let n = t.len();
        sim.force.reserve_exact(n);
        sim.p_tank.reserve_exact(n);
        sim.regime.reserve_exact(n);
        let g = self.geometry;
        let knees = &mut sim.knees;
        let (force, p_tank, regime) = (&mut sim.force, &mut sim.p_tank, &mut sim.regime);
        self.run_from(
            t,
            d,
            motion,
            p_t0_gauge,
            chamber,
            |i, f, pt, open, last_dir, knee| {
                force.push(f);
                p_tank.push(pt);
                regime.push(if last_dir == -1 {
                    Regime::Extension
                } else if open {
                    Regime::ValveOpen
                } else {
                    Regime::of_closed(d[i], &g)
                });
                if let Some(dk) = knee {
                    knees.push((i, dk, pt));
                }
            },
        );
    }

    /// The simulation loop: calls `out(i, force N, tank gauge Pa, valve open, last
    /// moving direction, knee d m if the valve opened on the way to sample i)` per sample.
    pub fn run(
        &self,
        t: &[f64],
        d: &[f64],
        motion: &Motion,
        p_t0_gauge: f64,
        out: impl FnMut(usize, f64, f64, bool, i8, Option<f64>),
    ) {
        self.run_from(t, d, motion, p_t0_gauge, ChamberStart::AT_REST, out)
    }

    /// How the predicted readings at one sample move with that sample's pump length `d`
    /// (at a sample where [`RestLevel`] holds the rest level, they do not: 0)
    /// (m), the gas state held: `(dF/dd N/m, dP_t/dd Pa/m)`, for chamber gauge pressure
    /// `p_gauge` (Pa), direction `dir` and valve state `open` as [`BoyleParams::run_from`]
    /// reports them. What an error in the measured `d` does to the prediction:
    /// - valve closed, `P V(d)^n = K`: `dP/dd = -n P A / V`, the tank unmoved;
    /// - valve open while compressing, `P (n V_t + V)^n` constant along the stroke:
    ///   `dP/dd = dP_t/dd = -n P A / (n V_t + V)` (the next sample starts from the same
    ///   invariant, so the error does not carry on);
    /// - valve open at rest (the chamber follows the tank), or the intake holding `P0`
    ///   while extending: `dP/dd = 0`;
    ///
    /// and `dF/dd = A dP/dd + (P - P0) dA/dd` (friction does not depend on `d`).
    pub fn readings_dd(&self, d: f64, p_gauge: f64, dir: i8, open: bool) -> (f64, f64) {
        let g = &self.geometry;
        let (a, p) = (g.area(d), self.p0 + p_gauge);
        let intake = dir == -1 && p_gauge.abs() <= 1e-9 * self.p0;
        let (dp, dpt) = if open && dir == 1 {
            let s = -self.n * p * a / (self.n * self.v_t + g.volume(d));
            (s, s)
        } else if open || intake {
            (0.0, 0.0)
        } else {
            (-self.n * p * a / g.volume(d), 0.0)
        };
        (a * dp + p_gauge * g.darea_dd(d), dpt)
    }
}

/// The pump length the model uses at a sample where it is not the sample's own: at rest
/// after a reversal the piston stands at the reversal's length ([`Motion::turn`], the
/// rest run's level fitted over its samples), so every sample of a dwell has one chamber
/// volume. Otherwise the chamber state that a dwell with the valve open leaves,
/// `K = P V(d)^n`, would carry the noise of its last sample's `d` into the whole
/// re-expansion that follows, where the chamber is smallest.
///
/// Found one sample at a time, the samples in order: the state is the level a reversal
/// set, held while the piston rests, so a pass over a long log needs no vector of levels
/// beside it.
#[derive(Debug, Clone, Copy, Default)]
pub struct RestLevel {
    held: Option<f64>,
}

impl RestLevel {
    /// The level at sample `i`, called for `i = 0, 1, 2, ...` in turn (the same `i` twice
    /// in a row gives the same answer). None: the sample's own length (moving, or at rest
    /// before the first reversal).
    pub fn at(&mut self, motion: &Motion, i: usize) -> Option<f64> {
        if let Some(dr) = motion.turn(i) {
            self.held = Some(dr);
        }
        if motion.dir.get(i).copied().unwrap_or(0) == 0 {
            self.held
        } else {
            self.held = None;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::strokes;

    fn params() -> BoyleParams {
        BoyleParams {
            p0: 101_325.0,
            v_t: 200e-6,
            geometry: Geometry::new(0.014, 0.017, 0.050, 0.056, 0.0),
            f_c: 0.0,
            c_v: 0.0,
            dp_c: 0.0,
            n: 1.0,
            leak_rate: 0.0,
        }
    }

    fn strokes_log(k: usize) -> (Vec<f64>, Vec<f64>) {
        strokes_log_at(k, 0.04)
    }

    fn strokes_log_at(k: usize, dt: f64) -> (Vec<f64>, Vec<f64>) {
        let (mut t, mut d) = (vec![], vec![]);
        let mut i = 0;
        loop {
            let tt = i as f64 * dt;
            let ph = tt % 20.0;
            if tt > 20.0 * k as f64 {
                break;
            }
            t.push(tt);
            d.push(if ph < 10.0 {
                0.104 - 0.01 * ph
            } else {
                0.004 + 0.01 * (ph - 10.0)
            });
            i += 1;
        }
        (t, d)
    }

    #[test]
    fn open_phase_conserves_p_times_total_volume_and_knee_is_boyle() {
        let p = params();
        let (t, d) = strokes_log(1);
        let m = strokes::motion(&t, &d);
        let pt0 = 150e3;
        let sim = p.simulate(&t, &d, &m, pt0);
        let g = &p.geometry;
        let (_, dk, _) = sim.knees[0];
        // knee: P0 V(d_max) = (P0 + pt0) V(d_C)
        let v_c = p.p0 * g.volume(0.104) / (p.p0 + pt0);
        assert!((g.volume(dk) - v_c).abs() < 1e-12, "{dk}");
        // end of compression: (P_t + P0)(V_t + V(d_min)) = (P0 + pt0)(V_t + V(d_C))
        let bottom = (0..t.len()).find(|&i| m.turn(i).is_some()).unwrap();
        let pt_end = sim.p_tank[bottom] + p.p0;
        let want = (p.p0 + pt0) * (p.v_t + v_c) / (p.v_t + g.volume(0.004));
        assert!((pt_end - want).abs() < 1e-6 * want, "{pt_end} {want}");
        // the gas pushed equals the tank's gain (n = 1, no leak): mass is conserved
        assert!(sim.force.iter().all(|f| f.is_finite() && *f >= -1e-9));
    }

    /// `readings_dd` is the change of the sample's own force and tank pressure when that
    /// sample's `d` alone moves (central differences, the motion held), in every regime:
    /// closed and open compression, re-expansion, intake, rest.
    #[test]
    fn readings_dd_is_the_response_to_one_samples_length() {
        let mut p = params();
        (p.n, p.geometry.v_c) = (1.2, 1.5e-6);
        let (t, d) = strokes_log(1);
        let m = strokes::motion(&t, &d);
        let sim = p.simulate(&t, &d, &m, 150e3);
        let mut level = RestLevel::default();
        let rest: Vec<Option<f64>> = (0..t.len()).map(|i| level.at(&m, i)).collect();
        let h = 1e-8;
        let (mut checked, mut moving) = (0, 0);
        for i in 1..t.len() - 1 {
            let near_turn = (i..=i + 1).any(|j| m.turn(j).is_some());
            let near_knee = sim.knees.iter().any(|k| k.0 == i || k.0 == i + 1);
            // dA/dd jumps at l1 and l2: a central difference across either has no meaning
            let g = &p.geometry;
            let on_kink = (d[i] - g.l1).abs() < 2.0 * h || (d[i] - g.l2).abs() < 2.0 * h;
            if near_turn || near_knee || on_kink {
                continue;
            }
            let at = |dd: f64| {
                let mut dp = d.clone();
                dp[i] += dd;
                let s = p.simulate(&t, &dp, &m, 150e3);
                (s.force[i], s.p_tank[i])
            };
            let ((f1, p1), (f0, p0)) = (at(h), at(-h));
            let (fd_f, fd_p) = ((f1 - f0) / (2.0 * h), (p1 - p0) / (2.0 * h));
            let open = sim.regime[i] == Regime::ValveOpen;
            let gauge = sim.force[i] / p.geometry.area(d[i]);
            let (df, dpt) = match rest[i] {
                Some(_) => (0.0, 0.0),
                None => p.readings_dd(d[i], gauge, m.dir[i], open),
            };
            assert!(
                (df - fd_f).abs() <= 1e-5 * fd_f.abs() + 1e-3,
                "{i}: {df} {fd_f}"
            );
            assert!(
                (dpt - fd_p).abs() <= 1e-5 * fd_p.abs() + 1e-1,
                "{i}: {dpt} {fd_p}"
            );
            checked += 1;
            moving += usize::from(df.abs() > 1.0);
        }
        assert!(checked > 400 && moving > 200, "{checked} {moving}");
    }

    #[test]
    fn leak_decays_the_tank_at_rest() {
        let mut p = params();
        p.leak_rate = 1.0 / 100.0;
        let t: Vec<f64> = (0..101).map(|i| i as f64).collect();
        let d = vec![0.104; 101];
        let m = strokes::motion(&t, &d);
        let sim = p.simulate(&t, &d, &m, 100e3);
        let want = 100e3 * (-1.0f64).exp();
        assert!((sim.p_tank[100] - want).abs() < 1e-6 * want);
    }

    /// The sample where the valve opens leaks the tank once: over strokes sampled at
    /// 0.25 s (a knee inside every fifth of a second of stroke) the tank ends where it
    /// does at 1 ms. Counting that sample's open part twice leaked about 0.1 s more per
    /// stroke, 1e-3 of the gauge pressure at tau = 100 s; what is left is the splitting
    /// of the open-valve leak, second order in the step.
    #[test]
    fn the_leak_is_counted_once_over_the_sample_where_the_valve_opens() {
        let mut p = params();
        p.leak_rate = 1.0 / 100.0;
        let end = |dt: f64| {
            let (t, d) = strokes_log_at(3, dt);
            let m = strokes::motion(&t, &d);
            let sim = p.simulate(&t, &d, &m, 150e3);
            let i = t.iter().rposition(|x| *x <= 60.0 + 1e-9).unwrap();
            assert!((t[i] - 60.0).abs() < 1e-9 && sim.knees.len() == 3);
            sim.p_tank[i]
        };
        let (coarse, fine) = (end(0.25), end(0.001));
        assert!(
            (coarse - fine).abs() < 1e-4 * fine,
            "{coarse} Pa at 0.25 s, {fine} Pa at 1 ms"
        );
    }
}
