//! The analytic sensitivities against central differences, for the baseline and every
//! pump effect, on logs sampled coarsely enough (20 Hz) that every valve opening falls
//! inside a step, and on a log cut inside a stroke with the valve open.

use super::super::tests::{own_log, truth};
use super::super::{weights, BoyleLayout, BoyleProblem};
use crate::dataset::PumpLog;
use crate::fit::nonlinear::numeric_jacobian;
use crate::fit::pump::prepare::prepare;
use crate::fit::user_terms::UserTerms;
use crate::fit::Problem;
use crate::model::pump::BoyleParams;
use crate::model::Effect;
use crate::rig::Rig;

/// Three logs of `tr`: a whole one from 0 kPa, one from 80 kPa, and one cut in the
/// middle of a compression with the valve open.
fn logs(tr: &BoyleParams) -> Vec<PumpLog> {
    let mut inside = own_log(tr, 20.0, 0.01, 4, 60e3, 9);
    let a = (1.0 + 2.0 * 20.7 + 8.4) as usize * 20;
    for v in [
        &mut inside.t,
        &mut inside.d,
        &mut inside.force,
        &mut inside.p_tank,
    ] {
        v.drain(..a);
    }
    inside.lines.drain(..a);
    inside.path = "cut.csv".into();
    vec![
        own_log(tr, 20.0, 0.01, 3, 0.0, 5),
        own_log(tr, 20.0, 0.007, 2, 80e3, 6),
        inside,
    ]
}

/// The analytic Jacobian and streamed normal equations of a fit with `effects` at the
/// nominal start moved by `shift` (solver units), against central differences: every
/// column within 1e-6 of its largest entry, the rows where a valve opens included.
fn check(tr: &BoyleParams, effects: &[Effect], shift: &[f64]) {
    check_on(&logs(tr), effects, shift)
}

/// [`check`] on `logs`.
fn check_on(logs: &[PumpLog], effects: &[Effect], shift: &[f64]) {
    check_with(logs, effects, shift, &UserTerms::default())
}

/// [`check_on`] with user terms beside the model (their parameters last).
fn check_with(logs: &[PumpLog], effects: &[Effect], shift: &[f64], user: &UserTerms) {
    let rig = Rig::default();
    let prepared = prepare(logs, &rig).unwrap();
    let layout = BoyleLayout::new(effects.to_vec(), prepared.len(), &rig);
    let mut problem = BoyleProblem::new(
        &prepared,
        layout.clone(),
        weights::uniform(&prepared, 0.05, 150.0),
        user,
    );
    let p_t0: Vec<f64> = prepared.iter().map(|p| p.p_t0).collect();
    let mut x = layout.start(&rig, None, &p_t0);
    x.extend(user.start(|_| None));
    for (v, s) in x.iter_mut().zip(shift) {
        *v += s;
    }
    // effective-variance weights, different for every reading
    problem.inv_sigma = weights::effective(&prepared, &layout, &x, (0.05, 150.0, 2e-6)).unwrap();
    let ours = problem.jacobian(&x).unwrap();
    let fd = numeric_jacobian(&problem, &x, 1e-6).unwrap();
    // the rows of the samples where a valve opens, and their neighbours
    let params = layout.params(&x).unwrap();
    let mut knee_rows = vec![];
    let mut at = 0;
    for (j, p) in prepared.iter().enumerate() {
        let mut sim = crate::model::pump::Simulation::default();
        let pt0 = x[layout.n_model() + j];
        params.simulate_into(
            &p.t,
            &p.d,
            &p.motion,
            pt0 * crate::units::KPA,
            p.chamber,
            &mut sim,
        );
        for k in &sim.knees {
            let n = p.t.len();
            for i in k.0.saturating_sub(1)..(k.0 + 2).min(n) {
                knee_rows.extend([at + i, at + n + i]);
            }
        }
        at += 2 * p.t.len();
    }
    assert!(
        knee_rows.len() >= 24,
        "{effects:?}: {} knee rows",
        knee_rows.len()
    );
    for j in 0..x.len() {
        let col = fd.column(j).amax();
        let err = (ours.column(j) - fd.column(j)).amax();
        assert!(col > 1e-3, "{effects:?} column {j} is empty");
        assert!(
            err <= 1e-6 * col,
            "{effects:?} column {j}: {err:e} of {col:e}"
        );
        let knee_err = knee_rows
            .iter()
            .map(|&i| (ours[(i, j)] - fd[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(
            knee_err <= 1e-6 * col,
            "{effects:?} column {j} at the knees: {knee_err:e}"
        );
    }
    let ne = problem.normal_equations(&x, 1e-6).unwrap();
    let mut r = Vec::new();
    assert!(problem.residuals(&x, &mut r));
    let dense = crate::fit::NormalEquations::from_jacobian(&r, &ours);
    for (a, b) in ne.jtj.iter().zip(&dense.jtj) {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{effects:?}: {a} vs {b}"
        );
    }
    for (a, b) in ne.jtr.iter().zip(&dense.jtr) {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{effects:?}: {a} vs {b}"
        );
    }
    let rtr: f64 = r.iter().map(|v| v * v).sum();
    assert!((ne.rtr - rtr).abs() <= 1e-12 * rtr, "{} vs {rtr}", ne.rtr);
}

#[test]
fn sensitivities_match_central_differences_for_every_pump_effect() {
    let base = truth();
    let shift = [0.1, -0.05, 0.08, 0.2, -0.3];
    check(&base, &[], &shift);
    let with = |f: &dyn Fn(&mut BoyleParams)| {
        let mut t = base;
        f(&mut t);
        t
    };
    check(&with(&|t| t.f_c = 1.2), &[Effect::SealFriction], &shift);
    check(&with(&|t| t.c_v = 80.0), &[Effect::ViscousFriction], &shift);
    check(
        &with(&|t| t.geometry.v_c = 1.5e-6),
        &[Effect::DeadVolume],
        &shift,
    );
    check(&with(&|t| t.dp_c = 12e3), &[Effect::ValveCracking], &shift);
    check(&with(&|t| t.n = 1.15), &[Effect::Polytropic], &shift);
    check(
        &with(&|t| t.leak_rate = 1.0 / 300.0),
        &[Effect::Leak],
        &shift,
    );
    let mut offsets = shift.to_vec();
    offsets.extend([0.4, -1.5]);
    check(&base, &[Effect::LoadCellOffset], &offsets);
    // everything at once, each effect away from its start
    let all = with(&|t| {
        (t.f_c, t.c_v, t.geometry.v_c) = (1.0, 50.0, 1.2e-6);
        (t.dp_c, t.n, t.leak_rate) = (9e3, 1.1, 1.0 / 500.0);
    });
    let mut moved = shift.to_vec();
    moved.extend([0.2, 0.01, 0.3, 2.0, 0.05, 1e-3, 0.4, -1.5]);
    check(
        &all,
        &[
            Effect::SealFriction,
            Effect::ViscousFriction,
            Effect::DeadVolume,
            Effect::ValveCracking,
            Effect::Polytropic,
            Effect::Leak,
            Effect::LoadCellOffset,
        ],
        &moved,
    );
}

/// A log that begins inside a compression with the valve still shut: its chamber starts
/// from the intake at the top (`P0 V(d_top)^n`, which moves with `n` and the geometry),
/// and the sensitivities carry that start. Beside it the whole log, for the knee rows.
#[test]
fn sensitivities_carry_the_start_of_a_log_that_begins_in_motion() {
    let mut tr = truth();
    (tr.f_c, tr.geometry.v_c, tr.dp_c, tr.n) = (1.2, 1.5e-6, 9e3, 1.15);
    let whole = own_log(&tr, 20.0, 0.01, 4, 60e3, 9);
    // 15 mm into the second compression: the closed chamber at about 15 kPa gauge, the
    // tank near 65 kPa
    let a = (1.0 + 20.7 + 1.5) as usize * 20;
    let mut inside = whole.clone();
    for v in [
        &mut inside.t,
        &mut inside.d,
        &mut inside.force,
        &mut inside.p_tank,
    ] {
        v.drain(..a);
    }
    inside.lines.drain(..a);
    inside.path = "in-motion.csv".into();
    let prepared = prepare(std::slice::from_ref(&inside), &Rig::default()).unwrap();
    assert!(
        matches!(
            prepared[0].chamber,
            crate::model::pump::chamber::ChamberStart::Intake { .. }
        ),
        "{:?}",
        prepared[0].chamber
    );
    let mut shift = vec![0.1, -0.05, 0.08, 0.2, -0.3];
    shift.extend([0.2, 0.3, 2.0, 0.05]);
    let effects = [
        Effect::SealFriction,
        Effect::DeadVolume,
        Effect::ValveCracking,
        Effect::Polytropic,
    ];
    check_on(&[whole, inside], &effects, &shift);
}

/// User terms through the modelled chamber pressure and area (the chain rule through
/// the simulation's lanes) and a pressure term, beside seal friction.
#[test]
fn user_terms_in_the_chamber_pressure_and_area_match_differences() {
    let file = crate::effect_file::EffectFile::parse(
        "[effects.u]\nkinds = [\"pump\"]\nforce = \"-(F0 + k_p * P_c) * sgn(v) + c * A / 100\"\npressure = \"g * P_c\"\n[effects.u.params]\nF0 = { unit = \"N\", start = 0.5, min = 0.0, max = 5.0 }\nc = { unit = \"N\", start = 0.2, min = -1.0, max = 1.0 }\ng = { unit = \"1\", start = 0.01, min = -1.0, max = 1.0 }\nk_p = { unit = \"N/kPa\", start = 0.01, min = -1.0, max = 1.0 }\n",
        std::path::Path::new("effects.toml"),
    )
    .unwrap();
    let user = UserTerms::of_file(&file.effects, &file, "effects.toml");
    let tr = truth();
    check_with(
        &logs(&tr),
        &[Effect::SealFriction],
        &[0.1, -0.05, 0.05],
        &user,
    );
}
