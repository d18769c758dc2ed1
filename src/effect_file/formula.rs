//! One expression of an effect file, compiled once by `exmex` into a flat expression and
//! evaluated per sample from the physical variables of PHYSICS.md and the effect's
//! parameters.

use crate::effect::sgn;
use exmex::prelude::*;
use exmex::{FloatOpsFactory, MakeOperators, Operator};

/// The physical variables an expression may use, in this order in [`Vars`].
///
/// `d` mm, `v` = dd/dt mm/s (0 at rest), `P_c` modelled chamber gauge pressure kPa,
/// `P_t` tank gauge pressure kPa, `t` s within its log, `stroke` 0, 1, ... within its log,
/// `A` active piston area mm^2.
pub const VARIABLES: [&str; 7] = ["d", "v", "P_c", "P_t", "t", "stroke", "A"];

/// The functions an expression may call beside `+ - * / ^`.
pub const FUNCTIONS: [&str; 9] = [
    "abs", "sqrt", "exp", "ln", "tanh", "min", "max", "sgn", "signum",
];

/// Values of [`VARIABLES`] at one sample, in that order.
pub type Vars = [f64; 7];

/// exmex's float operators, `signum` with PHYSICS.md's `sgn(0) = 0`, and `sgn` for it.
#[derive(Clone, Debug)]
pub struct Ops;

impl MakeOperators<f64> for Ops {
    fn make<'a>() -> Vec<Operator<'a, f64>> {
        let mut ops: Vec<Operator<'a, f64>> = FloatOpsFactory::<f64>::make()
            .into_iter()
            .filter(|o| o.repr() != "signum")
            .collect();
        ops.push(Operator::make_unary("sgn", sgn));
        ops.push(Operator::make_unary("signum", sgn));
        ops
    }
}

/// What one name of an expression stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    /// `VARIABLES[i]`
    Var(usize),
    /// the effect's parameter `i`
    Param(usize),
}

/// An expression compiled once, evaluated per sample.
#[derive(Debug, Clone)]
pub struct Formula {
    text: String,
    expr: FlatEx<f64, Ops>,
    slots: Vec<Slot>,
    /// `d formula / d parameter k`, where exmex can differentiate every operator used
    partials: Option<Vec<FlatEx<f64, Ops>>>,
}

/// Why an expression does not compile.
#[derive(Debug, Clone, PartialEq)]
pub struct FormulaError {
    /// byte offset in the expression where the trouble is
    pub offset: usize,
    /// what is wrong and what to do
    pub message: String,
}

/// The byte offset of the first whole-word occurrence of `name` in `text`.
fn find_word(text: &str, name: &str) -> usize {
    let word = |c: char| c.is_alphanumeric() || c == '_';
    let mut from = 0;
    while let Some(k) = text[from..].find(name) {
        let at = from + k;
        let before = text[..at].chars().next_back().is_none_or(|c| !word(c));
        let after = text[at + name.len()..]
            .chars()
            .next()
            .is_none_or(|c| !word(c));
        if before && after {
            return at;
        }
        from = at + name.len();
    }
    0
}

/// Where a syntax error most likely sits: an unbalanced parenthesis, a character no
/// expression holds, or else the start.
fn syntax_offset(text: &str) -> usize {
    let mut open = vec![];
    for (i, c) in text.char_indices() {
        match c {
            '(' => open.push(i),
            ')' if open.pop().is_none() => return i,
            c if !(c.is_alphanumeric() || "_+-*/^()., \t{}".contains(c)) => return i,
            _ => {}
        }
    }
    open.last().copied().unwrap_or(0)
}

impl Formula {
    /// Compile `text`; its names must be [`VARIABLES`] or `params`.
    pub fn compile(text: &str, params: &[String]) -> Result<Formula, FormulaError> {
        let expr = FlatEx::<f64, Ops>::parse(text).map_err(|e| FormulaError {
            offset: syntax_offset(text),
            message: format!("syntax error: {}", e.msg()),
        })?;
        if expr.var_names().len() > 32 {
            return Err(FormulaError {
                offset: 0,
                message: "more than 32 names in one expression".into(),
            });
        }
        let mut slots = vec![];
        for name in expr.var_names() {
            let slot = if let Some(i) = VARIABLES.iter().position(|v| v == name) {
                Slot::Var(i)
            } else if let Some(i) = params.iter().position(|p| p == name) {
                Slot::Param(i)
            } else {
                return Err(FormulaError {
                    offset: find_word(text, name),
                    message: format!(
                        "unknown name `{name}`: neither a variable ({}) nor a declared parameter ({}); declare it under [effects.<name>.params] or use a variable",
                        VARIABLES.join(", "),
                        if params.is_empty() { "none".to_string() } else { params.join(", ") }
                    ),
                });
            };
            slots.push(slot);
        }
        let partials = (0..params.len())
            .map(|k| match slots.iter().position(|s| *s == Slot::Param(k)) {
                Some(j) => expr.clone().partial(j).ok(),
                None => FlatEx::<f64, Ops>::parse("0").ok(),
            })
            .collect();
        Ok(Formula {
            text: text.to_string(),
            expr,
            slots,
            partials,
        })
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Whether the expression uses parameter `k`.
    pub fn uses_param(&self, k: usize) -> bool {
        self.slots.contains(&Slot::Param(k))
    }

    /// Whether the expression uses the variable `name` of [`VARIABLES`].
    pub fn uses_var(&self, name: &str) -> bool {
        VARIABLES
            .iter()
            .position(|v| *v == name)
            .is_some_and(|i| self.slots.contains(&Slot::Var(i)))
    }

    fn bind(&self, vars: &Vars, params: &[f64], buf: &mut [f64; 32]) -> usize {
        for (b, s) in buf.iter_mut().zip(&self.slots) {
            *b = match *s {
                Slot::Var(i) => vars[i],
                Slot::Param(i) => params.get(i).copied().unwrap_or(f64::NAN),
            };
        }
        self.slots.len()
    }

    /// The value at one sample (NaN where the expression is not defined there).
    pub fn eval(&self, vars: &Vars, params: &[f64]) -> f64 {
        let mut buf = [0.0; 32];
        let n = self.bind(vars, params, &mut buf);
        self.expr.eval(&buf[..n]).unwrap_or(f64::NAN)
    }

    /// `d value / d params` at one sample, when exmex differentiates every operator used.
    pub fn gradient(&self, vars: &Vars, params: &[f64]) -> Option<Vec<f64>> {
        let partials = self.partials.as_ref()?;
        let mut buf = [0.0; 32];
        let n = self.bind(vars, params, &mut buf);
        partials
            .iter()
            .map(|p| match p.var_names().len() {
                0 => p.eval(&[]).ok(),
                _ => p.eval(&buf[..n]).ok(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn functions_parse_and_sgn_of_zero_is_zero() {
        let p = vec!["F0".to_string(), "k_p".to_string()];
        let f = Formula::compile("-(F0 + k_p * P_c) * sgn(v)", &p).unwrap();
        let mut x: Vars = [0.0; 7];
        x[1] = -5.0;
        x[2] = 100.0;
        assert_eq!(f.eval(&x, &[0.8, 0.01]), 1.8);
        x[1] = 0.0;
        assert_eq!(f.eval(&x, &[0.8, 0.01]), 0.0);
        for text in [
            "abs(d) + sqrt(A) + exp(t) + tanh(v)",
            "min(d, v) + max(P_t, 1)",
            "signum(v)",
        ] {
            let f = Formula::compile(text, &p).unwrap_or_else(|e| panic!("{text}: {e:?}"));
            assert!(f.eval(&[1.0; 7], &[]).is_finite(), "{text}");
        }
        let m = Formula::compile("min(d, v)", &p).unwrap();
        assert_eq!(m.eval(&[3.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[]), 2.0);
    }

    #[test]
    fn a_gradient_matches_the_parameters() {
        let p = vec!["a".to_string(), "b".to_string()];
        let f = Formula::compile("a * d + b * d^2", &p).unwrap();
        let g = f.gradient(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[1.0, 1.0]);
        assert_eq!(g, Some(vec![2.0, 4.0]));
    }

    #[test]
    fn errors_say_where() {
        let p = vec!["F0".to_string()];
        let e = Formula::compile("F0 * sgn(v) + k_q", &p).unwrap_err();
        assert_eq!(e.offset, 14, "{e:?}");
        assert!(e.message.contains("k_q"), "{e:?}");
        let e = Formula::compile("F0 * (sgn(v)", &p).unwrap_err();
        assert_eq!(e.offset, 5, "{e:?}");
    }
}
