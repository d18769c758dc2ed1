//! How sure is each number: the 95 % interval of every parameter (profile likelihood,
//! [`super::profile`], or the covariance), the correlation matrix, and the parameter
//! combinations the data cannot separate. Every fitter ends by calling [`attach`].

use super::profile::{Budget, End, Profile, Z95};
use super::{FitResult, Problem};
use crate::modelfile::{Covariance, ModelFile};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// How a fit finds its intervals (`--intervals`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntervalMethod {
    /// the profile when it costs less than [`AUTO_BUDGET`] times the fit's evaluations
    /// (projected from the first parameter's profile, [`Budget`]), else the covariance
    Auto,
    /// profile likelihood, whatever it costs
    Profile,
    /// `value -+ 1.96 stderr`, clipped to the physical bounds
    #[default]
    Covariance,
    /// no intervals
    None,
}

/// `Auto` profiles when that costs less than this many times the fit's evaluations.
pub const AUTO_BUDGET: usize = 5;

/// |rho| above which two parameters are named as confounded.
pub const RHO_CONFOUNDED: f64 = 0.95;

impl IntervalMethod {
    /// Parse `auto`, `profile`, `covariance` or `none`.
    pub fn from_name(s: &str) -> Option<IntervalMethod> {
        match s.trim() {
            "auto" => Some(IntervalMethod::Auto),
            "profile" => Some(IntervalMethod::Profile),
            "covariance" => Some(IntervalMethod::Covariance),
            "none" => Some(IntervalMethod::None),
            _ => None,
        }
    }
}

pub use crate::modelfile::uncertainty::{Confounding, Interval, Uncertainty};

/// A parameter in words, for findings people read (one table for the whole tool).
pub fn words(name: &str) -> &str {
    match name {
        "V_t" => "tank volume",
        "bore" => "actuator bore",
        "bore1" => "first-stage bore",
        "bore2" => "second-stage bore",
        "l1" => "first-stage length",
        "l2" => "second-stage length",
        "F_c" => "seal friction",
        "c_v" => "viscous friction",
        "V_c" | "V_d" => "dead volume",
        "dP_c" => "valve cracking pressure",
        "n" => "polytropic index",
        "tau" => "leak time constant",
        "tau_d" => "valve delay",
        "beta" => "pressure dependence",
        "f_r" => "line resonance frequency",
        "zeta_r" => "line resonance damping",
        "k1" => "inertia term k1",
        "k2" => "damping term k2",
        "k3" => "gain k3",
        other => other,
    }
}

/// The file-unit parameters as a function of the solver's vector, in the covariance's order.
pub type FileValues<'a> = &'a (dyn Fn(&[f64]) -> Option<Vec<f64>> + Sync);

/// Fill `mf.uncertainty` from a nonlinear fit: intervals by `method`, the correlation of
/// `mf.covariance`, and the confounding found in the scaled Jacobian at the optimum. The
/// first `mf.covariance.names.len()` solver parameters are the model's, the rest
/// nuisance; `file_values` maps the solver vector to the named parameters. The optimum
/// in `mf` is never changed.
pub fn attach<P: Problem + ?Sized>(
    mf: &mut ModelFile,
    problem: &P,
    fit: &FitResult,
    file_values: FileValues<'_>,
    method: IntervalMethod,
    robust: bool,
) {
    let mut u = summarise(mf);
    u.confounded
        .extend(flat_directions(mf, problem, fit, file_values));
    let asked = method;
    let method = if robust && method != IntervalMethod::None {
        u.note = Some("profiles need the squares loss; covariance intervals instead".into());
        IntervalMethod::Covariance
    } else {
        method
    };
    u.method = "covariance".into();
    u.intervals = covariance_intervals(mf);
    match method {
        IntervalMethod::None => {
            u.method = "none".into();
            u.intervals.clear();
        }
        IntervalMethod::Covariance => {}
        IntervalMethod::Auto | IntervalMethod::Profile => {
            let limit = (asked == IntervalMethod::Auto).then(|| AUTO_BUDGET * fit.evaluations);
            match crate::progress::Context::default()
                .enter(|| profile_intervals(mf, problem, fit, file_values, limit))
            {
                Ok(iv) => {
                    u.method = "profile".into();
                    u.intervals = iv;
                }
                Err(why) => u.note = Some(format!("{why}; covariance intervals instead")),
            }
        }
    }
    mf.uncertainty = Some(u);
}

/// [`attach`] for a linear fit, where chi^2 is quadratic and the profile interval is
/// exactly `value -+ 1.96 stderr`.
pub fn attach_linear(mf: &mut ModelFile, method: IntervalMethod) {
    let mut u = summarise(mf);
    u.intervals = covariance_intervals(mf);
    u.method = match method {
        IntervalMethod::None => {
            u.intervals.clear();
            "none"
        }
        IntervalMethod::Covariance => "covariance",
        IntervalMethod::Auto | IntervalMethod::Profile => {
            u.note = Some(
                "linear in its coefficients: the profile is value -+ 1.96 stderr exactly (breakpoints held at the grid's)".into(),
            );
            "profile"
        }
    }
    .into();
    mf.uncertainty = Some(u);
}

/// Covariance intervals, `value -+ 1.96 stderr` within the bounds, for a fit that has no
/// profile to offer, with `note` saying why.
pub fn attach_covariance(mf: &mut ModelFile, note: &str) {
    let mut u = summarise(mf);
    u.intervals = covariance_intervals(mf);
    u.method = "covariance".into();
    u.note = Some(note.to_string());
    mf.uncertainty = Some(u);
}

/// The confounding a model file records; for a file written before intervals were, the
/// pairs its covariance names (the flat directions need the fit's Jacobian).
pub fn confounded(mf: &ModelFile) -> Vec<Confounding> {
    match &mf.uncertainty {
        Some(u) => u.confounded.clone(),
        None => summarise(mf).confounded,
    }
}

/// The correlation matrix and the confounded pairs of `mf.covariance`.
fn summarise(mf: &ModelFile) -> Uncertainty {
    let names = mf.covariance.names.clone();
    let matrix = crate::stats::correlation(&mf.covariance.matrix);
    let mut confounded = Vec::new();
    for i in 0..names.len() {
        for j in i + 1..names.len() {
            let rho = matrix[i][j];
            if rho.abs() > RHO_CONFOUNDED {
                confounded.push(Confounding {
                    parameters: vec![names[i].clone(), names[j].clone()],
                    rho: Some(rho),
                    singular_value: None,
                    meaning: pair_meaning(&names[i], &names[j], rho),
                });
            }
        }
    }
    Uncertainty {
        method: String::new(),
        note: None,
        intervals: BTreeMap::new(),
        correlation: Covariance { names, matrix },
        confounded,
    }
}

/// "dead volume and polytropic index move together (rho = 0.97): the data pin their
/// combination, not each".
pub fn pair_meaning(a: &str, b: &str, rho: f64) -> String {
    let how = if rho > 0.0 {
        "move together"
    } else {
        "trade off against each other"
    };
    format!(
        "{} and {} {how} (rho = {rho:.2}): the data pin their combination, not each",
        words(a),
        words(b)
    )
}

/// Physical bounds of a parameter (its effect's, else the base model's) and whether the
/// value sits on one.
fn bounds_of(mf: &ModelFile, name: &str) -> (f64, f64) {
    mf.physical_bounds(name)
        .unwrap_or((f64::NEG_INFINITY, f64::INFINITY))
}

fn at_bound(v: f64, se: f64, (lo, hi): (f64, f64)) -> bool {
    let tol = |b: f64| 1e-9 * b.abs().max(1.0) + 1e-3 * if se.is_finite() { se } else { 0.0 };
    (lo.is_finite() && v - lo <= tol(lo)) || (hi.is_finite() && hi - v <= tol(hi))
}

/// `value -+ 1.96 stderr`, clipped to the bounds; unknown (`None`) where the standard
/// error is not finite.
fn covariance_intervals(mf: &ModelFile) -> BTreeMap<String, Interval> {
    mf.parameters
        .iter()
        .map(|(name, p)| {
            let b = bounds_of(mf, name);
            let ok = p.stderr.is_finite();
            let iv = Interval {
                lo: ok.then(|| (p.value - Z95 * p.stderr).max(b.0)),
                hi: ok.then(|| (p.value + Z95 * p.stderr).min(b.1)),
                at_bound: at_bound(p.value, p.stderr, b),
            };
            (name.clone(), iv)
        })
        .collect()
}

/// Profile every named parameter; an error says why the covariance must stand in.
fn profile_intervals<P: Problem + ?Sized>(
    mf: &ModelFile,
    problem: &P,
    fit: &FitResult,
    file_values: FileValues<'_>,
    limit: Option<usize>,
) -> Result<BTreeMap<String, Interval>, String> {
    let names = &mf.covariance.names;
    let profiled = names
        .iter()
        .filter(|n| mf.parameters.contains_key(*n))
        .count();
    let mut budget = Budget::new(limit, 2 * profiled);
    let too_dear = || {
        format!(
            "profiles would cost more than {AUTO_BUDGET}x the fit ({} evaluations)",
            fit.evaluations
        )
    };
    let mut out = BTreeMap::new();
    for (i, name) in names.iter().enumerate() {
        let Some(p) = mf.parameters.get(name) else {
            continue;
        };
        let g = move |x: &[f64]| file_values(x).and_then(|v| v.get(i).copied());
        let bounds = bounds_of(mf, name);
        let prof = Profile {
            problem,
            fit,
            g: &g,
            stderr: p.stderr,
            bounds,
        };
        // the projected cost of all profiles, from the sides walked so far
        if budget.exceeded() {
            return Err(too_dear());
        }
        let Some((lo, hi)) = prof.ends(&mut budget) else {
            if budget.exceeded() {
                return Err(too_dear());
            }
            return Err(format!("the profile of {name} could not be followed"));
        };
        let at = at_bound(p.value, p.stderr, bounds);
        let end = |e: End| e.value();
        out.insert(
            name.clone(),
            Interval {
                lo: end(lo),
                hi: end(hi),
                at_bound: at,
            },
        );
    }
    Ok(out)
}

/// Typical magnitude of a parameter, the column scale of the Jacobian: its value, or its
/// effect's nominal magnitude where that is larger (a value near zero has no scale).
fn scale_of(mf: &ModelFile, name: &str, value: f64) -> f64 {
    let nominal = mf
        .effects
        .iter()
        .flat_map(|e| e.params(mf.kind).iter())
        .find(|s| s.name == name)
        .map(|s| s.nominal.abs())
        .unwrap_or(0.0);
    value.abs().max(nominal).max(1e-12)
}

/// The flat directions: right singular vectors of `J_m D / s`, where `J_m` is the
/// Jacobian with respect to the file-unit parameters with the nuisance parameters
/// projected out, `D` their scales and `s^2 = chi2 / (N - k)`. Moving the parameters by
/// the relative amounts `eps v` raises chi^2 by `(sigma eps)^2 s^2`, so a singular value
/// `sigma < 4` means the data pin that combination no better than 25 % (one standard
/// error). Listed when two or more parameters share the direction. Computed from the
/// normal equations ([`Problem::normal_equations`], streamed where the problem streams
/// them): the singular pairs of `J` are the eigenpairs of `J^T J`.
fn flat_directions<P: Problem + ?Sized>(
    mf: &ModelFile,
    problem: &P,
    fit: &FitResult,
    file_values: FileValues<'_>,
) -> Vec<Confounding> {
    scaled_gram(mf, problem, fit, file_values)
        .map(|m| gram_directions(&mf.covariance.names, &m))
        .unwrap_or_default()
}

/// The flat directions of a dense `J` ([`flat_directions`]).
#[cfg(test)]
fn directions(names: &[String], j: &DMatrix<f64>) -> Vec<Confounding> {
    gram_directions(names, &(j.transpose() * j))
}

/// The flat directions of `M = J^T J`: `sigma = sqrt(eigenvalue)`, largest first.
fn gram_directions(names: &[String], gram: &DMatrix<f64>) -> Vec<Confounding> {
    let eig = gram.clone().symmetric_eigen();
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    let mut out = Vec::new();
    for r in order {
        let sigma = eig.eigenvalues[r].max(0.0).sqrt();
        if sigma >= 4.0 || !sigma.is_finite() {
            continue;
        }
        let v: Vec<f64> = eig.eigenvectors.column(r).iter().copied().collect();
        let mut members: Vec<usize> = (0..v.len()).filter(|&c| v[c].abs() > 0.3).collect();
        if members.len() < 2 {
            continue;
        }
        members.sort_by(|a, b| v[*b].abs().total_cmp(&v[*a].abs()));
        let lead = v[members[0]].signum();
        let combo: Vec<String> = members
            .iter()
            .map(|&c| format!("{:+.2} {}", lead * v[c], names[c]))
            .collect();
        let spoken: Vec<&str> = members.iter().map(|&c| words(&names[c])).collect();
        out.push(Confounding {
            parameters: members.iter().map(|&c| names[c].clone()).collect(),
            rho: None,
            singular_value: Some(sigma),
            meaning: format!(
                "flat direction {} (relative changes, singular value {sigma:.3}): the data cannot separate {}",
                combo.join(" "),
                spoken.join(" and ")
            ),
        });
    }
    out
}

/// `(J_m D / s)^T (J_m D / s)` of [`flat_directions`], over the named parameters: the
/// nuisance parameters projected out by the Schur complement `A_mm - A_mn A_nn^+ A_nm`
/// of `A = J^T J` (the eigenvalues of `A_nn` below `1e-20` of the largest dropped, the
/// singular values below `1e-10`), then mapped to file units.
fn scaled_gram<P: Problem + ?Sized>(
    mf: &ModelFile,
    problem: &P,
    fit: &FitResult,
    file_values: FileValues<'_>,
) -> Option<DMatrix<f64>> {
    let k = mf.covariance.names.len();
    let x = &fit.params;
    // the solver's own at the optimum where it kept them (the same pass, made once)
    let ne = match &fit.normal_equations {
        Some(ne) => ne.clone(),
        None => problem.normal_equations(x, 1e-6)?,
    };
    let (m, big_k) = (ne.m, ne.k);
    if k == 0 || k > big_k || m <= big_k {
        return None;
    }
    let a = DMatrix::from_fn(big_k, big_k, |r, c| ne.at(r, c));
    let mut sm = a.view((0, 0), (k, k)).into_owned();
    if big_k > k {
        let n = big_k - k;
        let eig = a.view((k, k), (n, n)).into_owned().symmetric_eigen();
        let top = eig.eigenvalues.max();
        let amn = a.view((0, k), (k, n)).into_owned();
        for (c, l) in eig.eigenvalues.iter().enumerate() {
            if *l > 1e-20 * top {
                let w = &amn * eig.eigenvectors.column(c);
                sm -= &w * w.transpose() / *l;
            }
        }
    }
    // d(file)/d(solver) on the model block, by central differences
    let scales = problem.scales();
    let mut g = DMatrix::zeros(k, k);
    for c in 0..k {
        let h = 1e-6 * x[c].abs().max(scales.get(c).copied().unwrap_or(1.0).abs());
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[c] += h;
        xm[c] -= h;
        let (fp, fm) = (file_values(&xp)?, file_values(&xm)?);
        for r in 0..k {
            g[(r, c)] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    let gi = g.try_inverse()?;
    let gf = gi.transpose() * sm * &gi;
    let s = (fit.chi2 / (m - big_k) as f64).sqrt().max(1e-300);
    let file = file_values(x)?;
    let d: Vec<f64> = (0..k)
        .map(|c| scale_of(mf, &mf.covariance.names[c], file[c]) / s)
        .collect();
    Some(DMatrix::from_fn(k, k, |r, c| gf[(r, c)] * d[r] * d[c]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_columns_that_move_together_make_one_flat_direction() {
        // columns a and a(1 + 1e-4 noise): only their sum is pinned
        let names = vec!["V_d".to_string(), "n".to_string()];
        let j = DMatrix::from_fn(50, 2, |r, c| {
            let a = 10.0 * ((r as f64) * 0.3).sin();
            a * if c == 0 {
                1.0
            } else {
                1.0 + 1e-4 * ((r * 7 % 5) as f64)
            }
        });
        let d = directions(&names, &j);
        assert_eq!(d.len(), 1, "{d:?}");
        assert_eq!(d[0].parameters.len(), 2);
        assert!(
            d[0].meaning.contains("dead volume and polytropic index"),
            "{}",
            d[0].meaning
        );
    }

    #[test]
    fn a_pair_in_words() {
        assert_eq!(
            pair_meaning("V_d", "n", 0.97),
            "dead volume and polytropic index move together (rho = 0.97): the data pin their combination, not each"
        );
    }
}
