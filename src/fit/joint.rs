//! One least-squares problem over several kinds' problems that share parameters: the
//! joint fit of the whole rig (PHYSICS.md section 7 summed over the kinds).
//!
//! The joint vector `z` holds every kind's own parameters once and each shared parameter
//! once, in the coordinates of the first kind that names it. Kind `b`'s vector is
//! `x_b = x_b(z)`: an own entry is its entry of `z`; a shared entry is the other kind's
//! parameter carried through the file value they share,
//! `x_b,i = from_file_b(to_file_a(z_j))`, with `dx_b,i / dz_j = v'_a(z_j) / v'_b(x_b,i)`
//! ([`super::fitter::Slot`]). The cost is the kinds' sum,
//! `chi^2(z) = sum_b |r_b(x_b(z))|^2`, so its normal equations are the kinds' own,
//! each streamed as the kind streams it, carried through the chain `D_b = dx_b / dz`:
//! `J^T J = sum_b D_b^T (J_b^T J_b) D_b`, `J^T r = sum_b D_b^T (J_b^T r_b)`. A joint fit
//! costs about one pass over each kind's data per evaluation, as the kinds' own fits do.

use super::fitter::Slot;
use super::{FitResult, NormalEquations, Problem};

/// Where one of a block's parameters comes from in the joint vector.
pub enum Link {
    /// its own entry `z_j`
    Own(usize),
    /// a parameter shared with the kind that owns `z_j`: that kind's slot, then this one's
    Shared {
        /// the joint index
        z: usize,
        /// the owner's slot (its file value of `z_j`)
        owner: Slot,
        /// this kind's slot (its solver value of that file value)
        own: Slot,
    },
}

/// One kind's problem inside the joint one, with the link of each of its parameters.
pub struct Block<'a> {
    /// the kind's problem
    pub problem: &'a dyn Problem,
    /// one link per parameter of `problem`
    pub links: Vec<Link>,
}

impl Block<'_> {
    /// `x_b(z)` and the chain's diagonal `(j, dx_b,i / dz_j)` of each entry.
    pub fn x_of(&self, z: &[f64]) -> (Vec<f64>, Vec<(usize, f64)>) {
        self.links
            .iter()
            .map(|l| match l {
                Link::Own(j) => (z[*j], (*j, 1.0)),
                Link::Shared { z: j, owner, own } => {
                    let (v, dv) = (owner.to_file)(z[*j]);
                    let x = (own.from_file)(v);
                    let (_, dx) = (own.to_file)(x);
                    (x, (*j, dv / dx))
                }
            })
            .unzip()
    }
}

/// The kinds' problems as one ([`Problem`]), over `n` joint parameters.
pub struct JointProblem<'a> {
    /// the kinds' blocks
    pub blocks: Vec<Block<'a>>,
    /// joint parameters
    pub n: usize,
    /// each joint parameter's scale (its owner's)
    pub scales: Vec<f64>,
}

impl JointProblem<'_> {
    /// Scatter block `b`'s equations at `x_b` into the joint ones through its chain.
    fn scatter(&self, chain: &[(usize, f64)], ne: &NormalEquations, out: &mut NormalEquations) {
        let k = chain.len();
        for (a, &(ja, ca)) in chain.iter().enumerate() {
            out.jtr[ja] += ca * ne.jtr[a];
            for (b, &(jb, cb)) in chain.iter().enumerate() {
                out.jtj[ja * self.n + jb] += ca * cb * ne.jtj[a * k + b];
            }
        }
        out.rtr += ne.rtr;
        out.m += ne.m;
        out.evaluations = out.evaluations.max(ne.evaluations);
    }

    /// Kind `b`'s part of the joint result `res`: its parameters `x_b(z)`, the covariance
    /// carried through the chain (`C_b = D_b C_z D_b^T`), its own residuals and chi^2,
    /// the joint solver's evaluations and stop; no normal equations (the block's alone
    /// are not the joint's).
    pub fn part(&self, b: usize, res: &FitResult) -> FitResult {
        let (x, chain) = self.blocks[b].x_of(&res.params);
        let k = x.len();
        let mut covariance = vec![vec![0.0; k]; k];
        for (a, &(ja, ca)) in chain.iter().enumerate() {
            for (c, &(jc, cc)) in chain.iter().enumerate() {
                covariance[a][c] = ca * cc * res.covariance[ja][jc];
            }
        }
        let offset: usize = self.blocks[..b]
            .iter()
            .map(|bl| self.len_of(bl, &res.params))
            .sum();
        let residuals =
            res.residuals[offset..offset + self.len_of(&self.blocks[b], &res.params)].to_vec();
        FitResult {
            stderr: (0..k).map(|i| covariance[i][i].max(0.0).sqrt()).collect(),
            params: x,
            covariance,
            chi2: residuals.iter().map(|r| r * r).sum(),
            residuals,
            evaluations: res.evaluations,
            termination: res.termination.clone(),
            normal_equations: None,
        }
    }

    /// The joint optimum of the kinds' quadratic models about their own optima: one
    /// Gauss-Newton step from `z0` in which block `b`'s equations at its own optimum
    /// `x_b*` (`own[b]`: `x_b*` and `J_b^T J_b`, `J_b^T r_b` there) stand in for those at
    /// `x_b(z0)`, `z1 = z0 - H^-1 g` with `H = sum_b D_b^T H_b D_b` and
    /// `g = sum_b D_b^T (g_b + H_b (x_b(z0) - x_b*))`. It costs no pass over the data; a
    /// joint fit started there has only the kinds' curvature beyond the quadratic left
    /// to find. None where `H` is singular.
    pub fn quadratic_start(
        &self,
        z0: &[f64],
        own: &[(&[f64], &NormalEquations)],
    ) -> Option<Vec<f64>> {
        let mut eq = NormalEquations::new(self.n);
        for (b, (x_star, ne)) in self.blocks.iter().zip(own) {
            let (x, chain) = b.x_of(z0);
            let k = x.len();
            let mut moved = (*ne).clone();
            for a in 0..k {
                moved.jtr[a] += (0..k)
                    .map(|c| ne.jtj[a * k + c] * (x[c] - x_star[c]))
                    .sum::<f64>();
            }
            self.scatter(&chain, &moved, &mut eq);
        }
        // scaled by the diagonal, then Cholesky
        let n = self.n;
        let d: Vec<f64> = (0..n).map(|a| eq.jtj[a * n + a].max(0.0).sqrt()).collect();
        if d.iter().any(|v| !(*v > 0.0) || !v.is_finite()) {
            return None;
        }
        let h = nalgebra::DMatrix::from_fn(n, n, |a, c| eq.jtj[a * n + c] / (d[a] * d[c]));
        let g = nalgebra::DVector::from_fn(n, |a, _| eq.jtr[a] / d[a]);
        let step = h.cholesky()?.solve(&g);
        let z1: Vec<f64> = (0..n).map(|a| z0[a] - step[a] / d[a]).collect();
        z1.iter().all(|v| v.is_finite()).then_some(z1)
    }

    fn len_of(&self, block: &Block<'_>, z: &[f64]) -> usize {
        let mut out = vec![];
        block.problem.residuals(&block.x_of(z).0, &mut out);
        out.len()
    }
}

impl Problem for JointProblem<'_> {
    fn n_params(&self) -> usize {
        self.n
    }

    fn residuals(&self, z: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        let mut part = vec![];
        for b in &self.blocks {
            if !b.problem.residuals(&b.x_of(z).0, &mut part) {
                return false;
            }
            out.extend_from_slice(&part);
        }
        true
    }

    fn normal_equations(&self, z: &[f64], fd_step: f64) -> Option<NormalEquations> {
        let mut out = NormalEquations::new(self.n);
        for b in &self.blocks {
            let (x, chain) = b.x_of(z);
            let ne = b.problem.normal_equations(&x, fd_step)?;
            self.scatter(&chain, &ne, &mut out);
        }
        Some(out)
    }

    fn residuals_and_normal_equations(
        &self,
        z: &[f64],
        fd_step: f64,
        out: &mut Vec<f64>,
    ) -> Option<NormalEquations> {
        out.clear();
        let mut eq = NormalEquations::new(self.n);
        let mut part = vec![];
        for b in &self.blocks {
            let (x, chain) = b.x_of(z);
            let ne = b
                .problem
                .residuals_and_normal_equations(&x, fd_step, &mut part)?;
            out.extend_from_slice(&part);
            self.scatter(&chain, &ne, &mut eq);
        }
        Some(eq)
    }

    /// Whenever one block fuses its residuals and equations (the pump's streamed pass):
    /// a trial then costs that block one pass, not a value pass and, taken, a second one
    /// for its equations; a block that does not fuse makes its two calls either way.
    fn fuses_residuals(&self) -> bool {
        self.blocks.iter().any(|b| b.problem.fuses_residuals())
    }

    fn streams_normal_equations(&self) -> bool {
        self.blocks
            .iter()
            .all(|b| b.problem.streams_normal_equations())
    }

    fn scales(&self) -> Vec<f64> {
        self.scales.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::{solve, SolveOptions};

    /// `y = a + b t` sampled twice: as one problem, and as two kinds that share `a`
    /// (one of them holding it as `ln a`).
    struct Line {
        t: Vec<f64>,
        y: Vec<f64>,
        log_a: bool,
    }
    impl Problem for Line {
        fn n_params(&self) -> usize {
            2
        }
        fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
            out.clear();
            let a = if self.log_a { x[0].exp() } else { x[0] };
            out.extend(self.t.iter().zip(&self.y).map(|(t, y)| a + x[1] * t - y));
            true
        }
    }

    #[test]
    fn a_shared_parameter_is_fitted_once_from_both_kinds() {
        let t: Vec<f64> = (0..20).map(f64::from).collect();
        let noise = |i: usize| ((i * 7919) % 13) as f64 / 13.0 - 0.5;
        let y1: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| 2.0 + 0.5 * t + 0.1 * noise(i))
            .collect();
        let y2: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| 2.0 - 0.3 * t + 0.1 * noise(i + 5))
            .collect();
        let (p1, p2) = (
            Line {
                t: t.clone(),
                y: y1.clone(),
                log_a: true,
            },
            Line {
                t: t.clone(),
                y: y2.clone(),
                log_a: false,
            },
        );
        let slot = |log: bool| Slot {
            index: 0,
            to_file: if log {
                Box::new(|x: f64| (x.exp(), x.exp()))
            } else {
                Box::new(|x| (x, 1.0))
            },
            from_file: if log {
                Box::new(|v: f64| v.ln())
            } else {
                Box::new(|v| v)
            },
        };
        let joint = JointProblem {
            blocks: vec![
                Block {
                    problem: &p1,
                    links: vec![Link::Own(0), Link::Own(1)],
                },
                Block {
                    problem: &p2,
                    links: vec![
                        Link::Shared {
                            z: 0,
                            owner: slot(true),
                            own: slot(false),
                        },
                        Link::Own(2),
                    ],
                },
            ],
            n: 3,
            scales: vec![1.0; 3],
        };
        let res = solve(&joint, &[0.0, 0.0, 0.0], &SolveOptions::default()).unwrap();
        // the same fit written by hand: y = a + b1 t (first half), a + b2 t (second)
        let mut rows = vec![];
        for (i, t) in t.iter().enumerate() {
            rows.push(([1.0, *t, 0.0], y1[i]));
            rows.push(([1.0, 0.0, *t], y2[i]));
        }
        let a = nalgebra::DMatrix::from_fn(rows.len(), 3, |i, j| rows[i].0[j]);
        let y = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
        let want = (a.transpose() * &a)
            .lu()
            .solve(&(a.transpose() * y))
            .unwrap();
        assert!(
            (res.params[0].exp() - want[0]).abs() < 1e-8,
            "{} {}",
            res.params[0].exp(),
            want[0]
        );
        assert!((res.params[1] - want[1]).abs() < 1e-8);
        assert!((res.params[2] - want[2]).abs() < 1e-8);
        // the second kind's part carries a = exp(z0) with d a / d z0 = a
        let part = joint.part(1, &res);
        assert!((part.params[0] - want[0]).abs() < 1e-8);
        let c = &res.covariance;
        let a0 = res.params[0].exp();
        assert!(
            (part.covariance[0][0] - a0 * a0 * c[0][0]).abs()
                <= 1e-12 * c[0][0].abs().max(1e-30) * a0 * a0
        );
        assert_eq!(part.residuals.len(), 20);
        // each line fitted alone, then the quadratic start: for lines it is the optimum
        let r1 = solve(&p1, &[0.0, 0.0], &SolveOptions::default()).unwrap();
        let r2 = solve(&p2, &[0.0, 0.0], &SolveOptions::default()).unwrap();
        let (n1, n2) = (
            r1.normal_equations.clone().unwrap(),
            r2.normal_equations.clone().unwrap(),
        );
        let z0 = [r1.params[0], r1.params[1], r2.params[1]];
        let z1 = joint
            .quadratic_start(&z0, &[(&r1.params, &n1), (&r2.params, &n2)])
            .unwrap();
        // the first line's intercept is held as ln a: its quadratic model is exact to
        // first order only, so one step lands within the curvature's reach
        assert!(
            (z1[0].exp() - want[0]).abs() < 1e-3,
            "{} {}",
            z1[0].exp(),
            want[0]
        );
        assert!((z1[2] - want[2]).abs() < 1e-3, "{} {}", z1[2], want[2]);
    }
}
