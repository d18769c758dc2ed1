//! User effects (an effect file's formulas) as terms of a kind's own least-squares
//! problem, so that they are fitted by the same solver, normal equations, bounds,
//! covariance and intervals as the catalogue's effects. The kind's problem adds
//!
//! ```text
//! r_f,i += T_f(vars_i, u) / sigma_f,i      r_p,i += T_p(vars_i, u) KPA / sigma_p,i
//! ```
//!
//! to each force and tank-pressure residual, with the term's sensitivities
//! `dT/du` (the formula's symbolic partials, [`crate::effect_file::formula`]) and, where
//! a variable is modelled (`P_c`, `A`), `dT/dvar dvar/dtheta` through the model's own.
//!
//! Each parameter `u` is held by the solver through a sigmoid onto its declared range,
//! `u = min + (max - min) s(x)`, `s(x) = 1 / (1 + exp(-x))`, so no step leaves it; its
//! start is the declared one (or a parent's value), kept a thousandth of the range inside.

use crate::effect_file::formula::Vars;
use crate::effect_file::record::{self, Record};
use crate::effect_file::{CustomParam, EffectFile, UserEffect};
use crate::modelfile::ModelFile;
use crate::Result;

/// The user effects of one fit, their parameters side by side in the order given, each
/// with the record a model file keeps of it.
#[derive(Debug, Clone, Default)]
pub struct UserTerms {
    effects: Vec<UserEffect>,
    records: Vec<Record>,
    /// where each effect's parameters start in `u`
    at: Vec<usize>,
    params: Vec<CustomParam>,
}

/// How far inside its range a start at a bound is put, relative to the range.
const INSIDE: f64 = 1e-3;

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl UserTerms {
    /// The terms of `effects`, in that order, each with its record.
    pub fn new(effects: impl IntoIterator<Item = (UserEffect, Record)>) -> UserTerms {
        let mut out = UserTerms::default();
        for (e, r) in effects {
            out.push(e, r);
        }
        out
    }

    fn push(&mut self, e: UserEffect, r: Record) {
        self.at.push(self.params.len());
        self.params.extend(e.params.iter().cloned());
        self.effects.push(e);
        self.records.push(r);
    }

    /// The terms of `effects` of the effect file `file`, recorded as `label`.
    pub fn of_file<'e>(
        effects: impl IntoIterator<Item = &'e UserEffect>,
        file: &EffectFile,
        label: &str,
    ) -> UserTerms {
        UserTerms::new(
            effects
                .into_iter()
                .map(|e| (e.clone(), Record::of(e, file, label))),
        )
    }

    /// The terms a model file records (compiled again from its records).
    pub fn of_model_file(m: &ModelFile) -> Result<UserTerms> {
        let here = std::path::PathBuf::from(format!("model file v{:04}", m.version));
        let records = record::records(m)?;
        let mut out = UserTerms::default();
        for r in records {
            out.push(r.compile(&here)?, r);
        }
        Ok(out)
    }

    /// These terms and `effect` with its record after them.
    pub fn and(&self, effect: &UserEffect, record: &Record) -> UserTerms {
        let mut out = self.clone();
        out.push(effect.clone(), record.clone());
        out
    }

    /// Record the terms in `m` (`extra.user_effects`), in place of any there.
    pub fn store(&self, m: &mut ModelFile) {
        if self.is_empty() && record::records(m).map_or(true, |r| r.is_empty()) {
            return;
        }
        if !m.extra.is_object() {
            m.extra = serde_json::json!({});
        }
        m.extra[record::KEY] = serde_json::to_value(&self.records).expect("records serialise");
    }

    /// One effect's terms alone, with a record that says so (for evaluating it along
    /// samples, never stored).
    pub fn lone(e: &UserEffect) -> UserTerms {
        let record = Record {
            name: e.name.clone(),
            kinds: e.kinds.clone(),
            force: None,
            pressure: None,
            params: Default::default(),
            states: Default::default(),
            file: String::new(),
            sha256: String::new(),
        };
        UserTerms::new(std::iter::once((e.clone(), record)))
    }

    /// Where each effect's parameters start in `u`.
    pub fn offsets(&self) -> &[usize] {
        &self.at
    }

    /// Whether there is no term.
    pub fn is_empty(&self) -> bool {
        self.effects.is_empty()
    }

    /// The effects.
    pub fn effects(&self) -> &[UserEffect] {
        &self.effects
    }

    /// The parameters, in solver order.
    pub fn params(&self) -> &[CustomParam] {
        &self.params
    }

    /// Number of parameters.
    pub fn n(&self) -> usize {
        self.params.len()
    }

    /// Whether some effect adds a tank-pressure term.
    pub fn acts_on_pressure(&self) -> bool {
        self.effects.iter().any(|e| e.pressure.is_some())
    }

    /// The physical values `u = min + (max - min) s(x)` of solver values `x`.
    pub fn values(&self, x: &[f64]) -> Vec<f64> {
        (self.params.iter().zip(x))
            .map(|(p, &x)| p.lower + (p.upper - p.lower) * sigmoid(x))
            .collect()
    }

    /// `du/dx = (max - min) s (1 - s)` at solver values `x`.
    pub fn derivatives(&self, x: &[f64]) -> Vec<f64> {
        (self.params.iter().zip(x))
            .map(|(p, &x)| {
                let s = sigmoid(x);
                (p.upper - p.lower) * s * (1.0 - s)
            })
            .collect()
    }

    /// The solver values of physical values: `given(name)` where it has a finite value
    /// (a parent's), else the declared start, each kept [`INSIDE`] of its range inside.
    pub fn start(&self, given: impl Fn(&str) -> Option<f64>) -> Vec<f64> {
        self.params
            .iter()
            .map(|p| {
                let v = given(&p.name).filter(|v| v.is_finite()).unwrap_or(p.start);
                let s = ((v - p.lower) / (p.upper - p.lower)).clamp(INSIDE, 1.0 - INSIDE);
                (s / (1.0 - s)).ln()
            })
            .collect()
    }

    /// The summed force term (N) at one sample.
    pub fn force(&self, vars: &Vars, u: &[f64]) -> f64 {
        self.sum(vars, u, |e| e.force.as_ref())
    }

    /// The summed tank-pressure term (kPa) at one sample.
    pub fn pressure(&self, vars: &Vars, u: &[f64]) -> f64 {
        self.sum(vars, u, |e| e.pressure.as_ref())
    }

    fn sum(
        &self,
        vars: &Vars,
        u: &[f64],
        which: impl Fn(&UserEffect) -> Option<&crate::effect_file::formula::Formula>,
    ) -> f64 {
        (self.effects.iter().zip(&self.at))
            .filter_map(|(e, &at)| which(e).map(|f| f.eval(vars, &u[at..at + e.params.len()])))
            .sum()
    }

    /// Whether the terms' rows can be computed for a whole log before the model runs
    /// ([`Self::force_block`]): no effect has a state, and no term reads a modelled
    /// variable (`P_c`, `P_t`, `A`, whose partials chain through the model's own).
    pub fn blockable(&self) -> bool {
        use crate::effect_file::formula::VARIABLES;
        use crate::effect_file::states::MODELLED;
        let modelled = |f: &crate::effect_file::formula::Formula| {
            (VARIABLES.iter().zip(MODELLED)).any(|(name, m)| m && f.uses_var(name))
        };
        self.effects.iter().all(|e| {
            e.states.is_empty()
                && e.force.as_ref().is_none_or(|f| !modelled(f))
                && e.pressure.as_ref().is_none_or(|f| !modelled(f))
        })
    }

    /// [`Self::force_partials`] at every sample of `vars` where the terms are
    /// [`Self::blockable`]: the summed force term (N) per sample and its partials in `u`
    /// ([`Self::n`] per sample, sample after sample), each to the bit what one call per
    /// sample gives, the formulas run over blocks of samples
    /// ([`crate::effect_file::formula::Formula::param_partials_block`]). None where a
    /// formula cannot run so.
    pub fn force_block(&self, vars: &[Vars], u: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        self.block(vars, u, |e| e.force.as_ref())
    }

    /// [`Self::force_block`] of the tank-pressure term (kPa).
    pub fn pressure_block(&self, vars: &[Vars], u: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        self.block(vars, u, |e| e.pressure.as_ref())
    }

    fn block(
        &self,
        vars: &[Vars],
        u: &[f64],
        which: impl Fn(&UserEffect) -> Option<&crate::effect_file::formula::Formula>,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        if !self.blockable() {
            return None;
        }
        let (n, nu) = (vars.len(), self.n());
        let (mut value, mut du) = (vec![0.0; n], vec![0.0; n * nu]);
        let (mut v, mut g) = (vec![0.0; n], vec![]);
        for (e, &at) in self.effects.iter().zip(&self.at) {
            let Some(f) = which(e) else { continue };
            let k = e.params.len();
            g.resize(n * k, 0.0);
            if !f.param_partials_block(vars, &u[at..at + k], &mut v, &mut g) {
                return None;
            }
            for i in 0..n {
                value[i] += v[i];
                du[i * nu + at..i * nu + at + k].copy_from_slice(&g[i * k..(i + 1) * k]);
            }
        }
        Some((value, du))
    }

    /// The force term at one sample, with its partials in the variables (into `dv`) and
    /// in `u` (into `du`, which has [`Self::n`] entries).
    pub fn force_partials(&self, vars: &Vars, u: &[f64], dv: &mut Vars, du: &mut [f64]) -> f64 {
        self.sum_partials(vars, u, dv, du, |e| e.force.as_ref())
    }

    /// [`Self::force_partials`] of the tank-pressure term (kPa).
    pub fn pressure_partials(&self, vars: &Vars, u: &[f64], dv: &mut Vars, du: &mut [f64]) -> f64 {
        self.sum_partials(vars, u, dv, du, |e| e.pressure.as_ref())
    }

    fn sum_partials(
        &self,
        vars: &Vars,
        u: &[f64],
        dv: &mut Vars,
        du: &mut [f64],
        which: impl Fn(&UserEffect) -> Option<&crate::effect_file::formula::Formula>,
    ) -> f64 {
        use crate::effect_file::states::MODELLED;
        *dv = [0.0; 7];
        du.fill(0.0);
        let mut value = 0.0;
        for (e, &at) in self.effects.iter().zip(&self.at) {
            let Some(f) = which(e) else { continue };
            let k = e.params.len();
            let own = &u[at..at + k];
            let mut dvars = [0.0; 7];
            value += f.value_partials_into(vars, own, &MODELLED, &mut dvars, &mut du[at..at + k]);
            dv.iter_mut().zip(dvars).for_each(|(a, b)| *a += b);
        }
        value
    }
}

/// Before solving: every user parameter must change the model at the start `x0`
/// (`(J^T J)_jj > 0`), and no two may change it only together (`|corr| > 1 - 1e-9`,
/// `corr_ab = A_ab / sqrt(A_aa A_bb)`, at the start and at the middle and a quarter of
/// the declared ranges alike); the user's parameters are the last
/// [`UserTerms::n`] of the problem's. Otherwise [`crate::Error::Data`] (exit 2) names the
/// parameter, and whether it changes the model at the middle of the declared ranges
/// (another start would help) or nowhere (it cancels out of the formula).
pub fn check_rank<P: crate::fit::Problem + ?Sized>(
    problem: &P,
    x0: &[f64],
    terms: &UserTerms,
    model_name: &dyn Fn(usize) -> String,
) -> Result<()> {
    if terms.is_empty() {
        return Ok(());
    }
    let k = problem.n_params();
    let at = k - terms.n();
    // where the residuals are undefined the solver's own message says so
    let Some(ne) = problem.normal_equations(x0, 1e-6) else {
        return Ok(());
    };
    let a = |i: usize, j: usize| ne.jtj[i * k + j];
    let peak = (0..k).map(|i| a(i, i)).fold(0.0, f64::max);
    let dead = |ne: &crate::fit::NormalEquations, j: usize| !(ne.jtj[j * k + j] > 1e-24 * peak);
    let name = |j: usize| &terms.params[j - at].name;
    let effect_of = |j: usize| {
        let i = terms.at.iter().rposition(|&s| s <= j - at).unwrap_or(0);
        &terms.effects[i].name
    };
    for j in at..k {
        if !dead(&ne, j) {
            continue;
        }
        let mut mid = x0.to_vec();
        mid[at..].fill(0.0);
        let elsewhere = problem
            .normal_equations(&mid, 1e-6)
            .is_some_and(|m| !dead(&m, j));
        let u = terms.values(&x0[at..])[j - at];
        let others: Vec<String> = (terms.params.iter().zip(terms.values(&x0[at..])))
            .filter(|(p, _)| p.name != *name(j))
            .map(|(p, v)| format!("{} = {v}", p.name))
            .collect();
        return Err(crate::Error::Data(if elsewhere {
            format!(
                "user effect `{}`: its parameter `{}` does not change the model at its start ({} = {u}{}{}), so it cannot be fitted from there; it does at the middle of the declared ranges: start it (or the parameters it multiplies) away from the values that switch it off",
                effect_of(j), name(j), name(j),
                if others.is_empty() { "" } else { ", " },
                others.join(", ")
            )
        } else {
            format!(
                "user effect `{}`: its parameter `{}` does not change the model anywhere in its declared range (it cancels out of the formula, or multiplies a term that is zero on these data): remove it, or write the formula so that it matters",
                effect_of(j), name(j)
            )
        }));
    }
    // a pair that moves the model alike at the start may part elsewhere (Stribeck's
    // `F_s` and `v_s` on logs of one speed each): refused only when it moves alike at
    // the middle and at a quarter of the declared ranges too (those two passes made
    // only for such a pair)
    let mut elsewhere: Option<Vec<crate::fit::NormalEquations>> = None;
    let alike = |ne: &crate::fit::NormalEquations, i: usize, j: usize| {
        let c = ne.jtj[i * k + j] / (ne.jtj[i * k + i] * ne.jtj[j * k + j]).sqrt();
        c.abs() > 1.0 - 1e-9
    };
    for j in at..k {
        for i in 0..j {
            if !alike(&ne, i, j) {
                continue;
            }
            let others = elsewhere.get_or_insert_with(|| {
                [0.0, -(3f64.ln())]
                    .iter()
                    .filter_map(|&s| {
                        let mut y = x0.to_vec();
                        y[at..].fill(s);
                        problem.normal_equations(&y, 1e-6)
                    })
                    .collect()
            });
            if !others.iter().all(|m| alike(m, i, j)) {
                continue;
            }
            let c = a(i, j) / (a(i, i) * a(j, j)).sqrt();
            return Err(crate::Error::Data(if i >= at {
                format!(
                    "user effect `{}`: its parameters `{}` and `{}` change the model only together (correlation {c:.10} at the start and across the declared ranges), so only their combination can be fitted: write the formula with one parameter in their place",
                    effect_of(j), name(i), name(j)
                )
            } else {
                let own = model_name(i);
                format!(
                    "user effect `{}`: its parameter `{}` changes the residuals exactly as the model's `{own}` does (correlation {c:.10} at the start and across the declared ranges), so the two cannot be fitted together: add it to a model without the effect that owns `{own}` (e.g. the model's parent), or drop that part of the formula",
                    effect_of(j), name(j)
                )
            }));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect_file::EffectFile;

    #[test]
    fn the_sigmoid_keeps_a_start_inside_and_maps_back() {
        let file = EffectFile::parse(
            "[effects.f]\nkinds = [\"pump\"]\nforce = \"a * v + b\"\n[effects.f.params]\na = { unit = \"N\", start = 0.0, min = 0.0, max = 2.0 }\nb = { unit = \"N\", start = 0.5, min = -1.0, max = 1.0 }\n",
            std::path::Path::new("effects.toml"),
        )
        .unwrap();
        let t = UserTerms::of_file(&file.effects, &file, "effects.toml");
        let x = t.start(|_| None);
        let u = t.values(&x);
        assert!((u[0] - 2e-3).abs() < 1e-12, "{u:?}");
        assert!((u[1] - 0.5).abs() < 1e-12, "{u:?}");
        let d = t.derivatives(&x);
        let h = 1e-6;
        let up = t.values(&[x[0] + h, x[1]]);
        assert!(((up[0] - u[0]) / h - d[0]).abs() < 1e-6 * d[0].abs().max(1e-9));
        let vars = [1.0, 3.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let (mut dv, mut du) = ([0.0; 7], vec![0.0; 2]);
        let f = t.force_partials(&vars, &u, &mut dv, &mut du);
        assert!((f - (u[0] * 3.0 + u[1])).abs() < 1e-12);
        assert_eq!(du, vec![3.0, 1.0]);
        // v is data: no partial asked for it
        assert_eq!(dv[1], 0.0, "{dv:?}");
    }
}
