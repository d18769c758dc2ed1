//! A scored test in words: "run an actuator log at 2 mm/s from 150 kPa: the standard error
//! of c_v falls from 0.08 to 0.01 N*s/mm and the F_c/c_v ambiguity is resolved".

use super::information::{After, Prior};
use super::{Ambiguity, Candidate, Criterion, TestPlan};
use crate::modelfile::ModelFile;
use std::collections::BTreeMap;

/// Pairs correlated beyond this are said to be confounded (issue 12).
const CONFOUNDED: f64 = 0.95;

/// A value to three significant digits.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

fn ambiguities(prior: &Prior, after: &After) -> Vec<Ambiguity> {
    let n = prior.names.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let rho = prior.corr[(i, j)];
            if rho.abs() > CONFOUNDED {
                out.push(Ambiguity {
                    parameters: [prior.names[i].clone(), prior.names[j].clone()],
                    rho_before: rho,
                    rho_after: after.corr[(i, j)],
                });
            }
        }
    }
    out
}

/// The candidate `test` with its standard errors, ambiguities and sentence.
pub(super) fn candidate(
    model: &ModelFile,
    prior: &Prior,
    test: TestPlan,
    after: &After,
    criterion: Criterion,
) -> Candidate {
    let names = &prior.names;
    let unit = |n: &str| {
        model
            .parameters
            .get(n)
            .map(|p| p.unit.clone())
            .unwrap_or_default()
    };
    let ambiguities = ambiguities(prior, after);
    // the parameter the test teaches most: the largest ratio of standard errors
    let best = (0..names.len())
        .max_by(|&a, &b| (prior.se[a] / after.se[a]).total_cmp(&(prior.se[b] / after.se[b])))
        .expect("a model has parameters");
    let mut meaning = format!(
        "run {}: the standard error of {} falls from {} to {} {}",
        test.describe(),
        names[best],
        sig(prior.se[best]),
        sig(after.se[best]),
        unit(&names[best])
    );
    for a in &ambiguities {
        let [p, q] = &a.parameters;
        if a.rho_after.abs() <= CONFOUNDED {
            meaning += &format!(
                " and the {p}/{q} ambiguity is resolved (rho {:.3} -> {:.2})",
                a.rho_before, a.rho_after
            );
        } else {
            meaning += &format!(
                "; {p} and {q} still move together (rho {:.3} -> {:.3})",
                a.rho_before, a.rho_after
            );
        }
    }
    let by_name = |v: &[f64]| -> BTreeMap<String, f64> {
        names.iter().cloned().zip(v.iter().copied()).collect()
    };
    Candidate {
        score: match criterion {
            Criterion::DOptimal => after.d_gain,
            Criterion::Confounded => after.confounded_gain,
        },
        d_gain: after.d_gain,
        confounded_gain: after.confounded_gain,
        stderr_before: by_name(&prior.se),
        stderr_after: by_name(&after.se),
        units: names.iter().map(|n| (n.clone(), unit(n))).collect(),
        ambiguities,
        meaning,
        test,
    }
}
