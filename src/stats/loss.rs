//! The loss a fit minimises and its IRLS weight `w(r) = rho'(r) / r`, for residuals in
//! noise floors (the fitting itself is [`crate::fit::robust`]):
//!
//! - squares: `rho = r^2`, `w = 1`;
//! - Huber, `k = 1.345`: `w = 1` for `|r| <= k`, `k / |r|` beyond;
//! - soft-L1: `rho = 2 (sqrt(1 + r^2) - 1)`, `w = 1 / sqrt(1 + r^2)`.

/// The loss a fit minimises.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Loss {
    /// sum of squares (the maximum-likelihood fit for Gaussian noise)
    #[default]
    Squares,
    /// Huber's loss, quadratic within 1.345 noise floors and linear beyond
    Huber,
    /// soft-L1, `2 (sqrt(1 + r^2) - 1)`: a smooth version of the absolute value
    SoftL1,
}

impl Loss {
    /// `squares`, `huber` or `soft-l1`.
    pub fn from_name(name: &str) -> Option<Loss> {
        match name.trim() {
            "squares" | "linear" => Some(Loss::Squares),
            "huber" => Some(Loss::Huber),
            "soft-l1" | "soft_l1" => Some(Loss::SoftL1),
            _ => None,
        }
    }

    /// The stable name.
    pub fn name(self) -> &'static str {
        match self {
            Loss::Squares => "squares",
            Loss::Huber => "huber",
            Loss::SoftL1 => "soft-l1",
        }
    }

    /// The IRLS weight of a residual `r` (in noise floors).
    pub fn weight(self, r: f64) -> f64 {
        match self {
            Loss::Squares => 1.0,
            Loss::Huber => {
                const K: f64 = 1.345;
                if r.abs() <= K {
                    1.0
                } else {
                    K / r.abs()
                }
            }
            Loss::SoftL1 => 1.0 / (1.0 + r * r).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_follow_their_losses() {
        assert_eq!(Loss::Squares.weight(10.0), 1.0);
        assert_eq!(Loss::Huber.weight(1.0), 1.0);
        assert!((Loss::Huber.weight(13.45) - 0.1).abs() < 1e-12);
        assert!((Loss::SoftL1.weight(0.0) - 1.0).abs() < 1e-12);
        assert!((Loss::SoftL1.weight(3.0) - 1.0 / 10f64.sqrt()).abs() < 1e-12);
        for l in [Loss::Squares, Loss::Huber, Loss::SoftL1] {
            assert_eq!(Loss::from_name(l.name()), Some(l));
        }
    }
}
