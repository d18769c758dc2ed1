//! Analytic sensitivities of the transient fit's residuals, streamed into the normal
//! equations (src/fit/normal.rs) one log at a time, in parallel over logs.
//!
//! The response is the state-space step response `x' = A(theta) x + B(theta) u`,
//! `y = x[out]` (src/model/transient.rs). Its sensitivities `S_i = dx/dtheta_i` obey the
//! variational equations
//!
//! `S_i' = A S_i + (dA/dtheta_i) x + (dB/dtheta_i) u`,  `S_i(t_s) = 0`,
//!
//! for `theta = (omega, zeta)`, plus `(omega_r, zeta_r)` with `line-resonance`. Stacked
//! with the state, `[x, S_1, .., S_p]` is one linear system with a block lower-triangular
//! matrix, sampled exactly by the same matrix-exponential discretisation as the response.
//! The rest is closed form: `y` is proportional to `1 / k3` (`dy/dk3 = -y / k3`), and `y`
//! depends on the step instant `t_s = t_c + tau_d` only through `t - t_s`, so
//! `dy/dt_s = -dy/dt = -x[out + 1]` (continuous at `t_s`: the response starts with zero
//! slope). Chain rules: `omega = omega_n (P_t0 / P_REF)^beta`,
//! `t_c = t_before + dt (1 + sin s) / 2`, `F = F_off + F_scale y + T(x, u)`.
//!
//! A user term `T(x_i, u)` enters through its partials in its parameters (the formula's
//! `value_partials`; the transient's variables are data, none is modelled) and, for a
//! plateau normalisation, through `F_scale = F_ref - F_off - mean_w T`:
//! `dF_i/du = dT_i/du - y_i mean_w dT/du`, times the sigmoid's `du/dx`.
//!
//! With `sensor-lag` the reading is the lag's exact step on `F` linear between samples,
//! `F_meas,i = e F_meas,i-1 + b0 F_i-1 + b1 F_i` ([`crate::model::lag`]), linear in `F`:
//! each row is lagged by the same recursion, `dF_meas,i/dtheta = e dF_meas,i-1/dtheta +
//! b0 dF_i-1/dtheta + b1 dF_i/dtheta`, and `tau_F`'s column adds the coefficients'
//! derivatives, `de/dtau F_meas,i-1 + db0/dtau F_i-1 + db1/dtau F_i` ([`LagRows`], as the
//! pump's sensitivities do).

use super::{plateau_window, scale, t_c, Prepared, TransientProblem};
use crate::fit::{NormalEquations, Problem};
use crate::model::lag::LagRows;
use crate::model::transient::{discretise, same_step, Mat, TransientModel, P_REF};
use crate::model::Effect;
use crate::units::MS;

/// The response of one log and its derivatives at each sample.
pub(crate) struct Sensitivities {
    /// `y` (delta, or the filtered `H delta` with line resonance)
    pub(crate) y: Vec<f64>,
    /// `dy/dt`, 1/s
    pub(crate) dy_dt: Vec<f64>,
    /// `dy/dtheta`, `p` per sample: `omega`, `zeta`, then `omega_r`, `zeta_r`
    pub(crate) dy: Vec<f64>,
    /// sensitivities per sample
    pub(crate) p: usize,
}

/// The augmented system `[[A, 0], [dA_i, A]]`, `[B, dB_i]` and the output index.
fn augmented(m: &TransientModel, p_t0_gauge: f64) -> (Mat, Vec<f64>, usize, usize) {
    let (a, b, out) = m.state_space(p_t0_gauge);
    let n = b.len();
    let w = m.omega_at(p_t0_gauge);
    let z = m.zeta;
    // (row, column, value) of dA/dtheta_i, and the index and value of dB/dtheta_i
    let mut da: Vec<Vec<(usize, usize, f64)>> = vec![
        vec![(1, 0, -2.0 * w), (1, 1, -2.0 * z)],
        vec![(1, 1, -2.0 * w)],
    ];
    let mut db: Vec<Option<(usize, f64)>> = vec![Some((1, 2.0 * w / m.k3)), None];
    if let Some((f_r, zeta_r)) = m.line {
        let wr = 2.0 * std::f64::consts::PI * f_r;
        da.push(vec![
            (3, 0, 2.0 * wr),
            (3, 2, -2.0 * wr),
            (3, 3, -2.0 * zeta_r),
        ]);
        da.push(vec![(3, 3, -2.0 * wr)]);
        db.extend([None, None]);
    }
    let p = da.len();
    let big = n * (1 + p);
    let mut rows = vec![0.0; big * big];
    for blk in 0..=p {
        for i in 0..n {
            for j in 0..n {
                rows[(blk * n + i) * big + blk * n + j] = a.at(i, j);
            }
        }
    }
    let mut bb = vec![0.0; big];
    bb[..n].copy_from_slice(&b);
    for (s, entries) in da.iter().enumerate() {
        for &(i, j, v) in entries {
            rows[((s + 1) * n + i) * big + j] = v;
        }
        if let Some((i, v)) = db[s] {
            bb[(s + 1) * n + i] = v;
        }
    }
    (Mat::from_rows(big, &rows), bb, out, p)
}

/// The response of `m` at times `t` to a command at `t_c` with its sensitivities, sampled
/// exactly as [`TransientModel::response`] samples the response.
pub(crate) fn response_with_sensitivities(
    m: &TransientModel,
    t: &[f64],
    t_c: f64,
    p_t0_gauge: f64,
) -> Sensitivities {
    let t_s = t_c + m.tau_d;
    let (a, b, out, p) = augmented(m, p_t0_gauge);
    let n_state = b.len() / (1 + p);
    let big = b.len();
    let mut s = Sensitivities {
        y: Vec::with_capacity(t.len()),
        dy_dt: Vec::with_capacity(t.len()),
        dy: Vec::with_capacity(t.len() * p),
        p,
    };
    let mut x: Option<Vec<f64>> = None;
    // the last interval's (h, Phi's nonzero entries (row, column, value), Gamma): Phi is
    // block lower-triangular, exact zeros above, so this skips more than half of it
    type Sparse = Vec<(usize, usize, f64)>;
    let mut cache: Option<(f64, Sparse, Vec<f64>)> = None;
    let sparse = |phi: &Mat| -> Sparse {
        (0..big * big)
            .map(|e| (e / big, e % big, phi.at(e / big, e % big)))
            .filter(|e| e.2 != 0.0)
            .collect()
    };
    let mut t_prev = t_s;
    for &tk in t {
        if tk < t_s {
            s.y.push(0.0);
            s.dy_dt.push(0.0);
            s.dy.extend(std::iter::repeat_n(0.0, p));
            continue;
        }
        let h = tk - t_prev;
        let next = match &x {
            None => discretise(&a, &b, h).1,
            Some(x0) => {
                // the same reuse rule as the response's: 1 ppm of the interval
                let fresh = cache.as_ref().is_none_or(|(hc, _, _)| !same_step(*hc, h));
                if fresh {
                    let (phi, gam) = discretise(&a, &b, h);
                    cache = Some((h, sparse(&phi), gam));
                }
                let (_, phi, gam) = cache.as_ref().expect("set above");
                let mut next = gam.clone();
                phi.iter().for_each(|&(i, j, v)| next[i] += v * x0[j]);
                next
            }
        };
        s.y.push(next[out]);
        s.dy_dt.push(next[out + 1]);
        s.dy.extend((1..=p).map(|blk| next[blk * n_state + out]));
        x = Some(next);
        t_prev = tk;
    }
    s
}

/// Each residual of log `i` (`p`) with its Jacobian row over the problem's parameters.
fn log_rows(
    problem: &TransientProblem<'_>,
    x: &[f64],
    model: &TransientModel,
    i: usize,
    p: &Prepared<'_>,
    mut visit: impl FnMut(f64, &[f64]),
) {
    let layout = &problem.layout;
    let k = layout.n_model();
    let n_par = problem.n_params();
    let signs = layout.signs(x);
    let s_i = if problem.hold_edges { 0.0 } else { x[k + i] };
    let p_t0 = if p.p_t0.is_finite() { p.p_t0 } else { P_REF };
    let f_off = layout.offset(x);
    // the user terms: their parameters u from the solver's values, du/dx, and the mean
    // of the term and of its partials over the plateau's window
    let (user, at) = (problem.user, problem.user_at());
    let (u, du_dx) = (user.values(&x[at..]), user.derivatives(&x[at..]));
    let (mut dv, mut du) = ([0.0; 7], vec![0.0; user.n()]);
    let (mut t_plateau, mut du_plateau) = (0.0, vec![0.0; user.n()]);
    if !user.is_empty() {
        let w = plateau_window(p.vars.len(), p.edge.index);
        let n_w = w.len().max(1) as f64;
        for x_n in &p.vars[w] {
            t_plateau += user.force_partials(x_n, &u, &mut dv, &mut du) / n_w;
            du_plateau
                .iter_mut()
                .zip(&du)
                .for_each(|(a, b)| *a += b / n_w);
        }
    }
    let fs = scale(p, f_off, t_plateau);
    let sens = response_with_sensitivities(model, &p.log.t, t_c(&p.edge, s_i), p_t0);
    let w = model.omega_at(p_t0);
    let dw_domega = if model.beta == 0.0 {
        1.0
    } else {
        w / model.omega_n
    };
    let dtc_ds = (p.edge.t_after - p.edge.t_before) * 0.5 * s_i.cos();
    let mut row = vec![0.0; n_par];
    // the load cell's lag: the reading and its row through the lag's recursion, `tau_F`'s
    // own column from its coefficients' derivatives (`tau = |x|`: times the sign)
    let mut lag = layout.at(Effect::SensorLag).map(|j| {
        let to_si = Effect::SensorLag.params(crate::dataset::Kind::Transient)[0].to_si;
        LagRows::new(layout.lag(x), Some(j), signs[j] * to_si, n_par)
    });
    for (n, (&y, &data)) in sens.y.iter().zip(&p.log.force).enumerate() {
        let dy = &sens.dy[n * sens.p..(n + 1) * sens.p];
        let slope = -sens.dy_dt[n];
        row.iter_mut().for_each(|v| *v = 0.0);
        row[0] = fs * dy[0] * dw_domega * signs[0];
        row[1] = fs * dy[1] * signs[1];
        row[2] = -fs * y / model.k3 * signs[2];
        let mut j = 3;
        for e in &layout.effects {
            match e {
                Effect::ValveDelay => row[j] = fs * slope * MS,
                Effect::PressureDependence => row[j] = fs * dy[0] * w * (p_t0 / P_REF).ln(),
                Effect::LineResonance => {
                    row[j] = fs * dy[2] * 2.0 * std::f64::consts::PI * signs[j];
                    row[j + 1] = fs * dy[3] * signs[j + 1];
                }
                Effect::LoadCellOffset => row[j] = if p.by_plateau { 1.0 - y } else { 1.0 },
                // the lag's column is the lag's own recursion, below
                Effect::SensorLag => {}
                // not transient effects: Layout::model refuses them
                Effect::SealFriction
                | Effect::ViscousFriction
                | Effect::DeadVolume
                | Effect::ValveCracking
                | Effect::Polytropic
                | Effect::Leak
                | Effect::ActuatorLeak => {}
            }
            j += e.params(crate::dataset::Kind::Transient).len();
        }
        if !problem.hold_edges {
            row[k + i] = fs * slope * dtc_ds;
        }
        let mut term = 0.0;
        if !user.is_empty() {
            term = user.force_partials(&p.vars[n], &u, &mut dv, &mut du);
            let held = if p.by_plateau { y } else { 0.0 };
            for j in 0..user.n() {
                row[at + j] = (du[j] - held * du_plateau[j]) * du_dx[j];
            }
        }
        let mut model = if user.is_empty() {
            f_off + fs * y
        } else {
            f_off + fs * y + term
        };
        if let Some(lag) = lag.as_mut() {
            model = lag.step(p.log.t[n], model, &mut row);
        }
        row.iter_mut().for_each(|v| *v /= problem.sigma);
        visit((model - data) / problem.sigma, &row);
    }
}

/// The normal equations of the transient problem at `x`, one log per thread.
pub(super) fn normal_equations(
    problem: &TransientProblem<'_>,
    x: &[f64],
) -> Option<NormalEquations> {
    let model = problem.layout.model(x)?;
    let n_par = problem.n_params();
    let one = |i: usize| {
        // row by row: the transient's optimum keeps its last digits (blocks, summed in
        // another order, move it by 3e-6 relative on the shipped data)
        let mut ne = NormalEquations::new(n_par);
        log_rows(problem, x, &model, i, &problem.logs[i], |r, row| {
            ne.add_row(r, row)
        });
        ne
    };
    let parts: Vec<NormalEquations> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..problem.logs.len())
            .map(|i| {
                let one = &one;
                sc.spawn(move || one(i))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("log thread"))
            .collect()
    });
    let mut ne = NormalEquations::new(n_par);
    parts.iter().for_each(|p| ne.merge(p));
    ne.symmetrise();
    ne.evaluations = 1;
    Some(ne)
}

/// The dense Jacobian of the transient problem at `x` (for the intervals and tests).
pub(super) fn jacobian(
    problem: &TransientProblem<'_>,
    x: &[f64],
) -> Option<nalgebra::DMatrix<f64>> {
    let model = problem.layout.model(x)?;
    let m: usize = problem.logs.iter().map(|p| p.log.t.len()).sum();
    let n_par = problem.n_params();
    let mut jac = nalgebra::DMatrix::zeros(m, n_par);
    let mut at = 0;
    for (i, p) in problem.logs.iter().enumerate() {
        log_rows(problem, x, &model, i, p, |_, row| {
            row.iter().enumerate().for_each(|(j, v)| jac[(at, j)] = *v);
            at += 1;
        });
    }
    Some(jac)
}

#[cfg(test)]
mod tests {
    use super::super::{prepare, Layout, TransientProblem};
    use crate::dataset::Kind;
    use crate::fit::nonlinear::numeric_jacobian;
    use crate::fit::user_terms::UserTerms;
    use crate::fit::FitOptions;
    use crate::fit::Problem;
    use crate::model::Effect;
    use crate::rig::Rig;
    use crate::synth::{simulate, SynthConfig};

    /// Two 0.2 s logs at 1 kHz with every transient effect on.
    fn logs() -> Vec<crate::dataset::TransientLog> {
        let mut cfg = SynthConfig {
            seed: 5,
            kinds: vec![Kind::Transient],
            ..SynthConfig::default()
        };
        cfg.transient.p_t0_kpa = vec![120.0, 240.0];
        cfg.transient.sample_hz = 1000.0;
        cfg.transient.duration_s = 0.2;
        cfg.transient.t_c_s = 0.05 + 0.37e-3;
        let cfg = cfg
            .with_effect(Effect::LineResonance, &[40.0, 0.06])
            .with_effect(Effect::ValveDelay, &[7.0])
            .with_effect(Effect::LoadCellOffset, &[0.4]);
        let rig = Rig::default();
        simulate(&cfg)
            .unwrap()
            .of(Kind::Transient)
            .map(|l| l.to_transient_log(&rig))
            .collect()
    }

    /// The analytic Jacobian against central differences (relative step 1e-6: truncation
    /// ~1e-12 and rounding ~1e-10 of a column's scale), at `x` for `effects`.
    fn check(effects: &[Effect], x_effects: &[f64], s: [f64; 2], hold_edges: bool) {
        check_with(
            effects,
            x_effects,
            s,
            hold_edges,
            &UserTerms::default(),
            &[],
        );
    }

    /// [`check`] with user terms `user` at the solver values `x_user` (after the instants).
    fn check_with(
        effects: &[Effect],
        x_effects: &[f64],
        s: [f64; 2],
        hold_edges: bool,
        user: &UserTerms,
        x_user: &[f64],
    ) {
        let logs = logs();
        let opts = FitOptions {
            user: user.clone(),
            ..FitOptions::default()
        };
        let prepared = prepare(&logs, &opts, &Rig::default(), true).unwrap();
        let problem = TransientProblem {
            logs: &prepared,
            layout: Layout {
                effects: effects.to_vec(),
            },
            user: &opts.user,
            sigma: 0.05,
            hold_edges,
        };
        let mut x = vec![2.0 * std::f64::consts::PI * 9.0, 0.6, 1.02];
        x.extend_from_slice(x_effects);
        x.extend(s);
        x.extend_from_slice(x_user);
        let ours = problem.jacobian(&x).unwrap();
        let fd = numeric_jacobian(&problem, &x, 1e-6).unwrap();
        let instants = problem.layout.n_model()..problem.user_at();
        for j in 0..x.len() {
            let col = fd.column(j).amax().max(1e-300);
            let err = (ours.column(j) - fd.column(j)).amax();
            assert!(
                err <= 1e-5 * col,
                "{effects:?} column {j}: {err:e} of {col:e}"
            );
            if !instants.contains(&j) || !hold_edges {
                assert!(col > 1e-6, "{effects:?} column {j} is empty");
            }
        }
        let ne = problem.normal_equations(&x, 1e-6).unwrap();
        let dense = crate::fit::NormalEquations::from_jacobian(
            &{
                let mut r = Vec::new();
                problem.residuals(&x, &mut r);
                r
            },
            &ours,
        );
        for (a, b) in ne.jtj.iter().zip(&dense.jtj) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn sensitivities_match_central_differences_for_every_transient_effect() {
        // s = 1.5: the command sits 0.1 % of a sample interval before the sample after
        // the edge, so one sample sits right at the step instant
        for s in [[0.3, -0.7], [1.5, -1.5]] {
            check(&[], &[], s, false);
            check(&[Effect::ValveDelay], &[4.0], s, true);
            check(&[Effect::ValveDelay], &[0.05], s, false);
            check(&[Effect::PressureDependence], &[0.3], s, false);
            check(&[Effect::LineResonance], &[38.0, 0.07], s, false);
            check(&[Effect::LoadCellOffset], &[0.3], s, false);
            check(&[Effect::SensorLag], &[0.008], s, false);
            // a magnitude stepped through zero carries its sign
            check(&[Effect::SensorLag], &[-0.03], s, false);
            check(
                &[
                    Effect::ValveDelay,
                    Effect::PressureDependence,
                    Effect::LineResonance,
                    Effect::LoadCellOffset,
                    Effect::SensorLag,
                ],
                &[6.0, 0.2, 41.0, 0.05, 0.35, 0.006],
                s,
                false,
            );
        }
    }

    /// A user term in `t`, `P_t`, `d` and `A`, nonlinear in one parameter: its columns
    /// (the formula's partials through the sigmoid, less the plateau's share) and every
    /// other column with it, against central differences.
    #[test]
    fn user_term_columns_match_central_differences() {
        let file = crate::effect_file::EffectFile::parse(
            "[effects.drift]\nkinds = [\"transient\"]\nforce = \"a * P_t * t + b * exp(-t / tau) + 1e-4 * A * a + 0 * d\"\n[effects.drift.params]\na = { unit = \"N/(kPa s)\", start = 0.01, min = -0.1, max = 0.1 }\nb = { unit = \"N\", start = 0.5, min = -2.0, max = 2.0 }\ntau = { unit = \"s\", start = 0.05, min = 0.001, max = 1.0 }\n",
            std::path::Path::new("effects.toml"),
        )
        .unwrap();
        let user = UserTerms::of_file(&file.effects, &file, "effects.toml");
        let xu = [0.4, -0.3, -2.0];
        check_with(&[], &[], [0.3, -0.7], false, &user, &xu);
        check_with(
            &[Effect::ValveDelay, Effect::LoadCellOffset],
            &[4.0, 0.3],
            [0.3, -0.7],
            true,
            &user,
            &xu,
        );
        // the user term is read through the load cell's lag with the rest
        check_with(
            &[Effect::LoadCellOffset, Effect::SensorLag],
            &[0.3, 0.01],
            [0.3, -0.7],
            false,
            &user,
            &xu,
        );
    }

    #[test]
    fn negative_magnitudes_carry_their_sign() {
        // omega_n, zeta, k3, f_r, zeta_r enter as |x|: the solver may step through zero
        check(&[Effect::LineResonance], &[-38.0, 0.07], [0.2, 0.4], false);
    }
}
