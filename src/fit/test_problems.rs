//! Least-squares problems the fitting modules' unit tests share.

use super::Problem;

/// `y = a exp(-b t)`: the residuals `a exp(-b t_i) - y_i` of the parameters `[a, b]`
/// against the data `y` at the times `t`.
pub(crate) struct Decay {
    /// the sample times
    pub t: Vec<f64>,
    /// the data at those times
    pub y: Vec<f64>,
}

impl Problem for Decay {
    fn n_params(&self) -> usize {
        2
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        out.extend(
            self.t
                .iter()
                .zip(&self.y)
                .map(|(t, y)| x[0] * (-x[1] * t).exp() - y),
        );
        true
    }
}
