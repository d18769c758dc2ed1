//! Analytic sensitivities of the Boyle-law fit's residuals, computed along the
//! simulation and streamed into the normal equations (src/fit/normal.rs) one log per
//! thread, never storing the m x k Jacobian.
//!
//! The simulation ([`BoyleParams::run_from`]) runs once over dual numbers
//! ([`crate::model::dual`]) whose lanes are the physical parameters `theta`: `V_t`, `A1`,
//! `A2`, `l2`, `l1`, `V_c`, `F_c`, `c_v`, `dP_c`, `n`, `1/tau` and the log's initial tank
//! pressure `P_t0`. Each step propagates `dK/dtheta` (`K = P V^n`, the chamber's
//! invariant) and `dP_t/dtheta` with the state, so each sample's `dF/dtheta` and
//! `dP_t/dtheta` come out of the same pass. The check valve opens at `V* = (K / (P_t +
//! dP_c))^(1/n)`, located in closed form inside the step, so the event's dependence on
//! `theta` (the jump condition: the step's open part `dt (V* - V1) / (V0 - V1)` and the
//! stroke integral from `V*`) is differentiated with it. The sensor offsets enter the
//! readings linearly: `dF_meas/dF_off = 1`, `dP_meas/dP_off = 1`.
//!
//! Each log's equations are summed over the lanes its residuals depend on, `A_theta =
//! sum (s_i dy_i/dtheta)(s_i dy_i/dtheta)^T`, then mapped to the solver vector by the
//! chain rule `J_x = J_theta G`, `G = dtheta/dx` ([`chain`]: the sigmoids of the
//! geometric parameters, `A = pi b^2 / 4`, the file units of the effects):
//! `J_x^T J_x = G^T A_theta G`, `J_x^T r = G^T J_theta^T r`.

use super::BoyleProblem;
use crate::effect_file::formula::Vars;
use crate::fit::normal::RowBlock;
use crate::fit::{NormalEquations, Problem};
use crate::model::dual::{Dual, Real};
use crate::model::lag::LagRows;
use crate::model::pump::{BoyleParams, Geometry};
use crate::model::Effect;
use crate::units::KPA as PA_PER_KPA;
use crate::units::{KPA, ML, MM, NS_PER_MM};

/// Dual lanes: the physical parameters the simulation depends on.
const LANES: usize = 12;
const V_T: usize = 0;
const A1: usize = 1;
const A2: usize = 2;
const L2: usize = 3;
const L1: usize = 4;
/// The dual lane of a pump effect's parameter after the geometric ones (`V_c`, `F_c`,
/// `c_v`, `dP_c`, `n`, `1/tau`, in order) and its SI unit per solver unit; None for the
/// readings' offsets (outside the simulation) and the effects of other kinds.
fn effect_lane(e: Effect) -> Option<(usize, f64)> {
    match e {
        Effect::DeadVolume => Some((5, ML)),
        Effect::SealFriction => Some((6, 1.0)),
        Effect::ViscousFriction => Some((7, NS_PER_MM)),
        Effect::ValveCracking => Some((8, KPA)),
        Effect::Polytropic => Some((9, 1.0)),
        Effect::Leak => Some((10, 1.0)),
        Effect::LoadCellOffset
        | Effect::SensorLag
        | Effect::ActuatorLeak
        | Effect::ValveDelay
        | Effect::PressureDependence
        | Effect::LineResonance => None,
    }
}
const PT0: usize = 11;
/// the readings' offsets, outside the simulation
const F_OFF: usize = 12;
const P_OFF: usize = 13;
/// the readings' lags, outside the simulation: their columns come from the lag's
/// recursion over the readings' rows ([`crate::model::lag::LagRows`])
const TAU_F: usize = 14;
const TAU_P: usize = 15;
/// the user terms' parameters, `U0 + k` ([`crate::fit::user_terms`]), outside the simulation
const U0: usize = 16;

/// `p` over dual numbers of `N` lanes: physical lane `l` on dual lane `at[l]` (none:
/// a constant, a parameter this fit does not move).
fn seeded<const N: usize>(p: &BoyleParams, at: &[Option<usize>; LANES]) -> BoyleParams<Dual<N>> {
    let g = &p.geometry;
    let var = |v: f64, lane: usize| match at[lane] {
        Some(i) => Dual::var(v, i),
        None => Dual::cst(v),
    };
    BoyleParams {
        p0: Dual::cst(p.p0),
        v_t: var(p.v_t, V_T),
        geometry: Geometry {
            a1: var(g.a1, A1),
            a2: var(g.a2, A2),
            l2: var(g.l2, L2),
            l1: var(g.l1, L1),
            v_c: var(g.v_c, 5),
        },
        f_c: var(p.f_c, 6),
        c_v: var(p.c_v, 7),
        dp_c: var(p.dp_c, 8),
        n: var(p.n, 9),
        leak_rate: var(p.leak_rate, 10),
    }
}

/// The chain rule `G = dtheta/dx` for log `log` at solver vector `x`: the lanes the
/// residuals depend on, in order, and `G` as one row of solver-space derivatives each.
fn chain(problem: &BoyleProblem<'_>, x: &[f64], log: usize) -> (Vec<usize>, Vec<Vec<f64>>) {
    let layout = &problem.layout;
    let k = problem.n_params();
    let mut rows: Vec<(usize, Vec<f64>)> = vec![];
    let mut put = |lane: usize, col: usize, v: f64| match rows.iter_mut().find(|r| r.0 == lane) {
        Some(r) => r.1[col] += v,
        None => {
            let mut r = vec![0.0; k];
            r[col] = v;
            rows.push((lane, r));
        }
    };
    put(V_T, 0, layout.geo(0, x[0]).1 * ML);
    for (i, lane) in [(1, A1), (2, A2)] {
        let (b, db) = layout.geo(i, x[i]);
        // A = pi b^2 / 4, b in m
        put(lane, i, std::f64::consts::PI * 0.5 * b * MM * db * MM);
    }
    let (l2, dl2) = layout.geo(3, x[3]);
    let (_, dl1) = layout.l1_of(l2, x[4]);
    put(L2, 3, dl2 * MM);
    // l1 = lo + (d_max - lo) s4 with lo = l2 + 0.05 mm: dl1/dl2 = 1 - s4
    put(L1, 3, dl2 * (1.0 - super::layout::sigmoid(x[4])) * MM);
    put(L1, 4, dl1 * MM);
    for &e in &layout.effects {
        if let (Some((lane, unit)), Some(s)) = (effect_lane(e), layout.slot(e)) {
            put(lane, s, unit);
        }
    }
    if let Some(s) = layout.slot(Effect::LoadCellOffset) {
        put(F_OFF, s, 1.0);
        put(P_OFF, s + 1, KPA);
    }
    if let Some(s) = layout.slot(Effect::SensorLag) {
        // tau = |x|
        let sign = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
        put(TAU_F, s, sign(x[s]));
        put(TAU_P, s + 1, sign(x[s + 1]));
    }
    put(PT0, layout.n_model() + log, KPA);
    let at = layout.n_params();
    for (u, du) in problem.user.derivatives(&x[at..]).into_iter().enumerate() {
        put(U0 + u, at + u, du);
    }
    rows.sort_by_key(|r| r.0);
    rows.into_iter().unzip()
}

/// Each residual of log `j` at `x`, its index in the log's residuals and its row over
/// the lanes `live` (sorted: the simulation's first, then the offsets'): the forces
/// first, then the tank pressures, as [`BoyleProblem::residuals`] orders and computes
/// them. The simulation carries as few dual lanes as the fit moves.
fn log_rows(
    problem: &BoyleProblem<'_>,
    params: &BoyleParams,
    x: &[f64],
    j: usize,
    live: &[usize],
    visit: impl FnMut(usize, f64, &[f64]),
) {
    let sim = live.iter().filter(|l| **l < LANES).count();
    match sim {
        0..=6 => log_rows_n::<6>(problem, params, x, j, live, visit),
        7..=8 => log_rows_n::<8>(problem, params, x, j, live, visit),
        _ => log_rows_n::<LANES>(problem, params, x, j, live, visit),
    }
}

/// [`log_rows`] on `N >= ` the simulation's live lanes.
fn log_rows_n<const N: usize>(
    problem: &BoyleProblem<'_>,
    params: &BoyleParams,
    x: &[f64],
    j: usize,
    live: &[usize],
    mut visit: impl FnMut(usize, f64, &[f64]),
) {
    let mut at = [None; LANES];
    let sim = live.iter().filter(|l| **l < LANES).count();
    for (i, &l) in live[..sim].iter().enumerate() {
        at[l] = Some(i);
    }
    let p = &problem.logs[j];
    let n = p.t.len();
    let (sf, sp) = problem.inv_sigma[j].split_at(n);
    let off = problem.layout.offset(x);
    let pt0 = x[problem.layout.n_model() + j] * KPA;
    let pt0 = at[PT0].map_or(Dual::cst(pt0), |i| Dual::<N>::var(pt0, i));
    // the offsets' columns: 1 on their own reading, 0 on the other
    let own = |lane: usize| {
        live[sim..]
            .iter()
            .map(move |l| f64::from(u8::from(*l == lane)))
    };
    let (f_off, p_off): (Vec<f64>, Vec<f64>) = (own(F_OFF).collect(), own(P_OFF).collect());
    let mut row = vec![0.0; live.len()];
    let fill = |row: &mut [f64], v: &Dual<N>, offs: &[f64], s: f64| {
        let (a, b) = row.split_at_mut(sim);
        a.iter_mut().zip(&v.du).for_each(|(r, d)| *r = d * s);
        b.iter_mut().zip(offs).for_each(|(r, o)| *r = o * s);
    };
    // the lags act on the readings' unscaled rows, which are scaled after them
    let lag = problem.layout.lag(x);
    let lagging = lag.any();
    let lane_at = |lane: usize| live.iter().position(|l| *l == lane);
    let mut lag_f = LagRows::new(lag.force, lane_at(TAU_F), 1.0, live.len());
    let mut lag_p = LagRows::new(lag.pressure, lane_at(TAU_P), 1.0, live.len());
    let dual = seeded::<N>(params, &at);
    let user = problem.user;
    let u = problem.user_values(x);
    // where each user parameter's lane sits in a row
    let u_at: Vec<Option<usize>> = (0..user.n())
        .map(|k| live.iter().position(|l| *l == U0 + k))
        .collect();
    let (mut dv, mut du) = ([0.0; 7], vec![0.0; user.n()]);
    let has_states = user.has_states();
    let mut walk = crate::fit::user_states::StateWalk::new(&user.layout(), live.len());
    let mut trow = vec![0.0; live.len()];
    // a term's row: its partials in the user parameters, and through the modelled
    // variables (P_c, P_t and A) in the simulation's lanes
    let add_term = |row: &mut [f64],
                    dv: &[f64; 7],
                    du: &[f64],
                    pc: &Dual<N>,
                    pt: &Dual<N>,
                    a: &Dual<N>,
                    s: f64| {
        let mm2 = MM * MM;
        for (l, r) in row[..sim].iter_mut().enumerate() {
            *r += s
                * (dv[2] * pc.du[l] / PA_PER_KPA
                    + dv[3] * pt.du[l] / PA_PER_KPA
                    + dv[6] * a.du[l] / mm2);
        }
        for (k, pos) in u_at.iter().enumerate() {
            if let Some(pos) = pos {
                row[*pos] += s * du[k];
            }
        }
    };
    let blocked = terms_ahead(problem, j, &u);
    let nu = user.n();
    let add_block = |row: &mut [f64], du: &[f64], i: usize, s: f64| {
        for (k, pos) in u_at.iter().enumerate() {
            if let Some(pos) = pos {
                row[*pos] += s * du[i * nu + k];
            }
        }
    };
    dual.run_from(
        &p.t,
        &p.d,
        &p.motion,
        pt0,
        p.chamber,
        |i, f, pt, _, _, _| {
            let (mut fr, mut pr) = (off.force_reading(f.re), off.pressure_reading(pt.re));
            let (s_f, s_p) = if lagging { (1.0, 1.0) } else { (sf[i], sp[i]) };
            fill(&mut row, &f, &f_off, s_f);
            if let Some(((value, du), _)) = &blocked {
                fr += value[i];
                add_block(&mut row, du, i, s_f);
            }
            let terms = (!user.is_empty() && blocked.is_none()).then(|| {
                let area = dual.geometry.area(p.d[i]);
                let pc = dual.chamber_gauge(f, &p.motion, i, area);
                (problem.vars(j, i, pc.re, pt.re, area.re), pc, pt, area)
            });
            // with states: each term's row through the states' rows, the states stepped
            // to this sample first
            let mut stated = |vars: &Vars,
                              (pc, pt, area): (&Dual<N>, &Dual<N>, &Dual<N>),
                              pressure: bool,
                              trow: &mut [f64]| {
                let mut explicit = |dv: &Vars, du: &[f64], row: &mut [f64]| {
                    add_term(row, dv, du, pc, pt, area, 1.0)
                };
                if !pressure {
                    walk.advance(&user.layout(), (p.t[i], vars, &u), &mut explicit);
                }
                user.term_row_in((vars, &u, pressure), &walk, &mut explicit, trow)
            };
            if let Some((vars, pc, pt_var, area)) = &terms {
                if has_states {
                    fr += stated(vars, (pc, pt_var, area), false, &mut trow);
                    row.iter_mut().zip(&trow).for_each(|(r, t)| *r += s_f * t);
                } else {
                    fr += user.force_partials(vars, &u, &mut dv, &mut du);
                    add_term(&mut row, &dv, &du, pc, pt_var, area, s_f);
                }
            }
            if lagging {
                fr = lag_f.step(p.t[i], fr, &mut row);
                row.iter_mut().for_each(|r| *r *= sf[i]);
            }
            visit(i, (fr - p.force[i]) * sf[i], &row);
            fill(&mut row, &pt, &p_off, s_p);
            if let Some((_, Some((value, du)))) = &blocked {
                pr += value[i] * KPA;
                add_block(&mut row, du, i, s_p * KPA);
            }
            if let Some((vars, pc, pt_var, area)) = &terms {
                if user.acts_on_pressure() && has_states {
                    pr += stated(vars, (pc, pt_var, area), true, &mut trow) * KPA;
                    row.iter_mut()
                        .zip(&trow)
                        .for_each(|(r, t)| *r += s_p * KPA * t);
                } else if user.acts_on_pressure() {
                    pr += user.pressure_partials(vars, &u, &mut dv, &mut du) * KPA;
                    add_term(&mut row, &dv, &du, pc, pt_var, area, s_p * KPA);
                }
            }
            if lagging {
                pr = lag_p.step(p.t[i], pr, &mut row);
                row.iter_mut().for_each(|r| *r *= sp[i]);
            }
            let r = super::weights::weighed(pr, p.p_tank[i], sp[i]);
            visit(n + i, r, &row);
        },
    );
}

/// A term's values and its partials in the user parameters, over a log's samples.
type Rows = (Vec<f64>, Vec<f64>);

/// The user terms' force and (where they act on it) tank-pressure rows for every sample
/// of log `j` at user values `u`, before the model runs: where the terms read nothing
/// the model runs ([`UserTerms::blockable`](crate::fit::user_terms::UserTerms::blockable)),
/// so that their variables are the log's own (`d`, `v`, `t`, `stroke`). None otherwise,
/// and the rows are made sample by sample, through the model's sensitivities.
fn terms_ahead(problem: &BoyleProblem<'_>, j: usize, u: &[f64]) -> Option<(Rows, Option<Rows>)> {
    let user = problem.user;
    if user.is_empty() || !user.blockable() {
        return None;
    }
    let n = problem.logs[j].t.len();
    let vars: Vec<Vars> = (0..n).map(|i| problem.vars(j, i, 0.0, 0.0, 0.0)).collect();
    let force = user.force_block(&vars, u)?;
    let pressure = match user.acts_on_pressure() {
        true => Some(user.pressure_block(&vars, u)?),
        false => None,
    };
    Some((force, pressure))
}

/// Log `j`'s normal equations over the solver vector: summed over its lanes, then
/// `G^T A G`, `G^T g`; its residuals into `residuals` where given.
fn log_equations(
    problem: &BoyleProblem<'_>,
    params: &BoyleParams,
    x: &[f64],
    j: usize,
    mut residuals: Option<&mut [f64]>,
) -> NormalEquations {
    let (live, g) = chain(problem, x, j);
    let l = live.len();
    let mut ne = NormalEquations::new(l);
    let mut block = RowBlock::new(l);
    log_rows(problem, params, x, j, &live, |i, r, row| {
        if let Some(out) = residuals.as_deref_mut() {
            out[i] = r;
        }
        block.push(&mut ne, r, row)
    });
    block.flush(&mut ne);
    ne.symmetrise();
    let k = problem.n_params();
    let mut out = NormalEquations::new(k);
    // G^T A: k x l
    let mut ga = vec![0.0; k * l];
    for a in 0..k {
        for q in 0..l {
            ga[a * l + q] = (0..l).map(|p| g[p][a] * ne.at(p, q)).sum();
        }
    }
    for a in 0..k {
        for b in 0..k {
            out.jtj[a * k + b] = (0..l).map(|q| ga[a * l + q] * g[q][b]).sum();
        }
        out.jtr[a] = (0..l).map(|p| g[p][a] * ne.jtr[p]).sum();
    }
    out.rtr = ne.rtr;
    out.m = ne.m;
    out
}

/// The normal equations of the Boyle problem at `x` (`params` its physical parameters),
/// one log per thread; with `residuals`, the residuals of the same pass into it, as
/// [`BoyleProblem::residuals`](crate::fit::Problem::residuals) orders them (the real
/// parts of the dual numbers are the real simulation's values).
pub(super) fn normal_equations(
    problem: &BoyleProblem<'_>,
    params: &BoyleParams,
    x: &[f64],
    residuals: Option<&mut Vec<f64>>,
) -> NormalEquations {
    let out = residuals.map(|r| super::log_parts(problem.logs, r));
    let parts = super::per_log(problem.logs.len(), |j| {
        let mut part = out
            .as_ref()
            .map(|o| o[j].lock().expect("one thread per log"));
        log_equations(problem, params, x, j, part.as_deref_mut().map(|p| &mut **p))
    });
    let mut ne = NormalEquations::new(problem.n_params());
    parts.iter().for_each(|p| ne.merge(p));
    ne.evaluations = 1;
    ne
}

/// The dense Jacobian of the Boyle problem at `x` (for the MINPACK solver and the
/// intervals), rows in the order of the residuals.
pub(super) fn jacobian(
    problem: &BoyleProblem<'_>,
    params: &BoyleParams,
    x: &[f64],
) -> nalgebra::DMatrix<f64> {
    let m: usize = problem.logs.iter().map(|p| 2 * p.t.len()).sum();
    let k = problem.n_params();
    let mut jac = nalgebra::DMatrix::zeros(m, k);
    let mut at = 0;
    for j in 0..problem.logs.len() {
        let (live, g) = chain(problem, x, j);
        log_rows(problem, params, x, j, &live, |i, _, row| {
            for (p, v) in row.iter().enumerate() {
                if *v != 0.0 {
                    for (b, gv) in g[p].iter().enumerate() {
                        jac[(at + i, b)] += v * gv;
                    }
                }
            }
        });
        at += 2 * problem.logs[j].t.len();
    }
    jac
}

#[cfg(test)]
mod tests;
