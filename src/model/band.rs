//! How far a model's output may move given its parameters' covariance: delta-method bands
//! and the principal axes of the covariance (the ±1σ variants of the C export).
//!
//! For an output `y(theta)` of the parameters `theta` (file units) with covariance `C`
//! (the model file's `covariance`, file units), the linearised (delta-method) variance is
//!
//! ```text
//! var y = g^T C g,   g_i = dy/dtheta_i = (y(theta + h_i e_i) - y(theta - h_i e_i)) / (2 h_i)
//! ```
//!
//! with `h_i = 0.01 sqrt(C_ii)`: small against the parameter's own spread, so `g` is the
//! slope the band linearises about, and large enough that the difference keeps its
//! digits. Where a shifted parameter leaves the model's domain (a bound), the nominal
//! stands in for that side (a one-sided difference). The band at a two-sided probability
//! `level` is `y +- z sigma`, `z = Phi^-1((1 + level) / 2)` (0.95 gives 1.96).
//!
//! Model files fitted apart are independent: the joint covariance of several files is
//! block diagonal. A file with parameters but no covariance has unknown variances: a
//! band that depends on one of its parameters has a NaN `sigma`.

use crate::modelfile::ModelFile;
use crate::{Error, Result};

/// An output with its delta-method band: `lo = nominal - z sigma`, `hi = nominal + z sigma`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// the output at the fitted parameters
    pub nominal: f64,
    /// lower end of the band
    pub lo: f64,
    /// upper end of the band
    pub hi: f64,
    /// the delta-method standard deviation `sqrt(g^T C g)` (NaN when a parameter the
    /// output depends on has no known variance)
    pub sigma: f64,
}

impl Band {
    /// `nominal +- z sigma`.
    pub fn new(nominal: f64, sigma: f64, z: f64) -> Band {
        Band {
            nominal,
            lo: nominal - z * sigma,
            hi: nominal + z * sigma,
            sigma,
        }
    }
}

/// The half-width in standard deviations of a two-sided normal interval holding
/// probability `level`: `z = Phi^-1((1 + level) / 2)`, i.e. `erf(z / sqrt 2) = level`
/// (0.6827 -> 1, 0.95 -> 1.96). `level` must lie strictly between 0 and 1.
pub fn z_of_level(level: f64) -> Result<f64> {
    if !(level > 0.0 && level < 1.0) {
        return Err(Error::Data(format!(
            "a band's level is a probability strictly between 0 and 1 (0.95 for a 95 % band), not {level}"
        )));
    }
    // erfc(z / sqrt 2) = 1 - level, erfc decreasing: bisect (60 halvings of [0, 40])
    let (mut a, mut b) = (0.0f64, 40.0f64);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if libm::erfc(m / std::f64::consts::SQRT_2) > 1.0 - level {
            a = m;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}

/// One uncertain parameter: which file, its name there, its value (file units).
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// index of the file among those given to [`Uncertain::of`]
    pub file: usize,
    /// its name in that file's `parameters`
    pub name: String,
    /// its fitted value, file units
    pub value: f64,
}

/// The parameters of one or more model files and their joint covariance (file units).
#[derive(Debug, Clone, PartialEq)]
pub struct Uncertain {
    /// the files, as given
    pub files: Vec<ModelFile>,
    /// the parameters, in the order of `covariance`
    pub params: Vec<Param>,
    /// joint covariance, block diagonal over files; NaN where unknown
    pub covariance: Vec<Vec<f64>>,
}

/// The two evaluations of a central difference in one parameter: `dy/dtheta_param =
/// (y(hi) - y(lo)) / width`.
#[derive(Debug, Clone)]
pub struct Stencil<M> {
    /// index into [`Uncertain::params`]
    pub param: usize,
    /// the model built with the parameter moved down (or the nominal, one-sided)
    pub lo: M,
    /// the model built with the parameter moved up (or the nominal, one-sided)
    pub hi: M,
    /// the parameter's distance from `lo` to `hi`, file units
    pub width: f64,
}

impl Uncertain {
    /// Gather the parameters named by each file's covariance (or, for a file without
    /// one, its parameters with unknown variance).
    pub fn of(files: &[&ModelFile]) -> Result<Uncertain> {
        let mut params = vec![];
        let mut blocks: Vec<(usize, Vec<Vec<f64>>)> = vec![];
        for (k, f) in files.iter().enumerate() {
            let cov = &f.covariance;
            let at = params.len();
            if cov.names.is_empty() {
                for (name, p) in &f.parameters {
                    params.push(Param {
                        file: k,
                        name: name.clone(),
                        value: p.value,
                    });
                }
                let n = params.len() - at;
                blocks.push((at, vec![vec![f64::NAN; n]; n]));
                continue;
            }
            let n = cov.names.len();
            if cov.matrix.len() != n || cov.matrix.iter().any(|r| r.len() != n) {
                return Err(file_err(
                    f,
                    format!("the covariance names {n} parameters but its matrix is not {n} x {n}"),
                ));
            }
            for name in &cov.names {
                let value = f.value(name).ok_or_else(|| {
                    file_err(
                        f,
                        format!(
                            "the covariance names `{name}`, which is not one of its parameters"
                        ),
                    )
                })?;
                params.push(Param {
                    file: k,
                    name: name.clone(),
                    value,
                });
            }
            blocks.push((at, cov.matrix.clone()));
        }
        let n = params.len();
        let mut covariance = vec![vec![0.0; n]; n];
        for (at, m) in blocks {
            for (i, row) in m.iter().enumerate() {
                covariance[at + i][at..at + row.len()].copy_from_slice(row);
            }
        }
        Ok(Uncertain {
            files: files.iter().map(|f| (*f).clone()).collect(),
            params,
            covariance,
        })
    }

    /// The files with each parameter moved by `shift[i]` (file units).
    pub fn shifted(&self, shift: &[f64]) -> Vec<ModelFile> {
        let mut files = self.files.clone();
        for (p, s) in self.params.iter().zip(shift) {
            if let Some(q) = files[p.file].parameters.get_mut(&p.name) {
                q.value = p.value + s;
            }
        }
        files
    }

    /// Build the central-difference stencils of every parameter with `build`, which turns
    /// the (shifted) files into whatever the output is evaluated on. A parameter of unknown
    /// variance is moved by `1e-6 |theta|` (its slope decides whether the band is unknown).
    pub fn stencils<M>(
        &self,
        build: impl Fn(&[ModelFile]) -> Result<M>,
    ) -> Result<Vec<Stencil<M>>> {
        let n = self.params.len();
        let mut out = vec![];
        for (i, p) in self.params.iter().enumerate() {
            let var = self.covariance[i][i];
            let h = if var.is_finite() {
                0.01 * var.max(0.0).sqrt()
            } else {
                1e-6 * p.value.abs().max(1e-12)
            };
            if h == 0.0 {
                continue;
            }
            let at = |s: f64| {
                let mut shift = vec![0.0; n];
                shift[i] = s;
                build(&self.shifted(&shift))
            };
            let (lo, hi, width) = match (at(-h), at(h)) {
                (Ok(lo), Ok(hi)) => (lo, hi, 2.0 * h),
                (Err(_), Ok(hi)) => (build(&self.files)?, hi, h),
                (Ok(lo), Err(_)) => (lo, build(&self.files)?, h),
                (Err(e), Err(_)) => {
                    return Err(file_err(
                        &self.files[p.file],
                        format!(
                            "the model cannot be evaluated with `{}` moved by +-{h:e} from {}: {e}",
                            p.name, p.value
                        ),
                    ))
                }
            };
            out.push(Stencil {
                param: i,
                lo,
                hi,
                width,
            });
        }
        Ok(out)
    }

    /// The gradient of an output, `g_i = (y(hi) - y(lo)) / width` (0 for parameters
    /// without a stencil: a zero variance).
    pub fn gradient<M>(&self, stencils: &[Stencil<M>], y: impl Fn(&M) -> f64) -> Vec<f64> {
        let mut g = vec![0.0; self.params.len()];
        for s in stencils {
            g[s.param] = (y(&s.hi) - y(&s.lo)) / s.width;
        }
        g
    }

    /// `sqrt(g^T C g)`; a term whose slope is exactly 0 adds nothing even where the
    /// covariance is unknown, any other unknown entry makes the result NaN.
    pub fn sigma(&self, g: &[f64]) -> f64 {
        let mut var = 0.0;
        for (i, gi) in g.iter().enumerate().filter(|(_, v)| **v != 0.0) {
            for (j, gj) in g.iter().enumerate().filter(|(_, v)| **v != 0.0) {
                var += gi * self.covariance[i][j] * gj;
            }
        }
        var.max(0.0).sqrt()
    }

    /// The band of one output: its nominal value and the slope from the stencils.
    pub fn band<M>(
        &self,
        stencils: &[Stencil<M>],
        nominal: f64,
        z: f64,
        y: impl Fn(&M) -> f64,
    ) -> Band {
        Band::new(nominal, self.sigma(&self.gradient(stencils, y)), z)
    }

    /// Bands of a vector output (one model evaluation gives every value, as a
    /// prediction over a log does): `eval` of the nominal files and of each stencil.
    pub fn bands(
        &self,
        level: f64,
        eval: impl Fn(&[ModelFile]) -> Result<Vec<f64>>,
    ) -> Result<Vec<Band>> {
        let z = z_of_level(level)?;
        let nominal = eval(&self.files)?;
        let stencils = self.stencils(&eval)?;
        for s in &stencils {
            if s.lo.len() != nominal.len() || s.hi.len() != nominal.len() {
                return Err(Error::Data(format!(
                    "the output changed length when `{}` moved ({} values, not {})",
                    self.params[s.param].name,
                    s.lo.len().min(s.hi.len()),
                    nominal.len()
                )));
            }
        }
        Ok(nominal
            .iter()
            .enumerate()
            .map(|(k, &y)| self.band(&stencils, y, z, |m| m[k]))
            .collect())
    }
}

/// A principal axis of the covariance: each parameter's shift (file units) one standard
/// deviation along it.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// the shift of each of [`Uncertain::params`], file units
    pub shift: Vec<f64>,
    /// the eigenvalue of the correlation matrix this axis belongs to (they sum to the
    /// number of parameters that vary; a large one is a direction the parameters move
    /// together in, a small one a combination the data pin)
    pub eigenvalue: f64,
}

impl Uncertain {
    /// The principal axes of the covariance, largest first: with `C = S R S`
    /// (`S = diag(sigma_i)`, `R` the correlation matrix) and `R = U L U^T`, axis `k` shifts
    /// the parameters by `S u_k sqrt(l_k)`. The axes of `R` rather than `C` do not depend
    /// on the units the parameters are written in, and the shifts reproduce the
    /// covariance exactly: `sum_k shift_k shift_k^T = C`. Parameters with zero variance
    /// do not move; axes with `l_k < 1e-9 l_max` (combinations the data pin to 3e-5 of
    /// the widest spread) are left out. Each axis points where its largest component is
    /// positive. Fails when a variance or covariance is not known.
    pub fn principal_axes(&self) -> Result<Vec<Axis>> {
        for (i, p) in self.params.iter().enumerate() {
            if let Some(j) = (0..self.params.len()).find(|&j| !self.covariance[i][j].is_finite()) {
                return Err(file_err(
                    &self.files[p.file],
                    format!(
                        "the covariance of `{}` and `{}` is not known; refit the model to get one",
                        p.name, self.params[j].name
                    ),
                ));
            }
        }
        let moving: Vec<usize> = (0..self.params.len())
            .filter(|&i| self.covariance[i][i] > 0.0)
            .collect();
        let m = moving.len();
        if m == 0 {
            return Ok(vec![]);
        }
        let sd: Vec<f64> = moving
            .iter()
            .map(|&i| self.covariance[i][i].sqrt())
            .collect();
        let r = nalgebra::DMatrix::from_fn(m, m, |a, b| {
            self.covariance[moving[a]][moving[b]] / (sd[a] * sd[b])
        });
        let eig = nalgebra::SymmetricEigen::new(r);
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let l_max = eig.eigenvalues[order[0]];
        let mut axes = vec![];
        for k in order {
            let l = eig.eigenvalues[k];
            if !(l >= 1e-9 * l_max) {
                continue;
            }
            let u = eig.eigenvectors.column(k);
            let big = (0..m)
                .max_by(|&a, &b| u[a].abs().total_cmp(&u[b].abs()))
                .unwrap_or(0);
            let sign = if u[big] < 0.0 { -1.0 } else { 1.0 };
            let mut shift = vec![0.0; self.params.len()];
            for (a, &i) in moving.iter().enumerate() {
                shift[i] = sign * sd[a] * u[a] * l.sqrt();
            }
            axes.push(Axis {
                shift,
                eigenvalue: l,
            });
        }
        Ok(axes)
    }
}

fn file_err(f: &ModelFile, message: String) -> Error {
    Error::ModelFile {
        path: format!("{} model v{:04}", f.kind.name(), f.version).into(),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn z_of_the_usual_levels() {
        for (level, z) in [
            (0.95, 1.959_963_984_540_054),
            (0.682_689_492_137_086, 1.0),
            (0.99, 2.575_829_303_548_901),
        ] {
            assert!((z_of_level(level).unwrap() - z).abs() < 1e-9, "{level}");
        }
        for bad in [0.0, 1.0, -0.5, 95.0, f64::NAN] {
            assert!(z_of_level(bad).is_err(), "{bad}");
        }
    }
}
