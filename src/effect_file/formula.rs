//! One expression of an effect file, compiled once by `exmex` into a flat expression and
//! evaluated per sample from the physical variables of PHYSICS.md and the effect's
//! parameters.

mod explain;
mod tape;

use super::syntax::{self, Node};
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
    /// the expression as parsed, for messages about a sample where it is not finite
    tree: Node,
    /// the parameters' names, in the order of `params`
    params: Vec<String>,
    expr: FlatEx<f64, Ops>,
    slots: Vec<Slot>,
    /// the value and its partials in one pass ([`tape`]), where every function has a rule
    tape: Option<tape::Tape>,
    /// whether the expression uses each of [`VARIABLES`]
    var_used: [bool; 7],
}

/// What each name of `expr` stands for: a variable or one of `params`; None for a name
/// that is neither, or more than 32 names.
fn slots_of(expr: &FlatEx<f64, Ops>, params: &[String]) -> Option<Vec<Slot>> {
    if expr.var_names().len() > 32 {
        return None;
    }
    expr.var_names()
        .iter()
        .map(|name| match VARIABLES.iter().position(|v| v == name) {
            Some(i) => Some(Slot::Var(i)),
            None => params.iter().position(|p| p == name).map(Slot::Param),
        })
        .collect()
}

/// The values of `slots` at one sample into `buf`; their number.
fn bind(slots: &[Slot], vars: &Vars, params: &[f64], buf: &mut [f64; 32]) -> usize {
    for (b, s) in buf.iter_mut().zip(slots) {
        *b = match *s {
            Slot::Var(i) => vars[i],
            Slot::Param(i) => params.get(i).copied().unwrap_or(f64::NAN),
        };
    }
    slots.len()
}

/// Why an expression does not compile.
#[derive(Debug, Clone, PartialEq)]
pub struct FormulaError {
    /// byte offset in the expression where the trouble is
    pub offset: usize,
    /// what is wrong and what to do
    pub message: String,
}

impl FormulaError {
    /// The 1-based character position of the trouble in the expression `text`.
    pub fn column(&self, text: &str) -> usize {
        syntax::column(text, self.offset)
    }
}

/// The value of a named constant of the language (`PI`, `E`, `TAU`, ...), as
/// [`Formula::compile`] reads a name that is neither a variable nor a parameter.
pub fn constant(name: &str) -> Option<f64> {
    vocabulary()
        .1
        .into_iter()
        .find(|c| c.0 == name)
        .map(|c| c.1)
}

/// Every function a formula may call, with its number of arguments: [`FUNCTIONS`] and
/// the rest of exmex's (`sin`, `atan2`, `log10`, `round`, ...).
pub fn functions() -> Vec<(String, usize)> {
    vocabulary().0
}

/// The functions exmex evaluates with [`Ops`], each with its number of arguments
/// (`min(a, b)` 2, `sqrt(x)` 1), and its named constants (`PI`, `E`, ...).
fn vocabulary() -> (Vec<(String, usize)>, Vec<(String, f64)>) {
    let (mut functions, mut constants) = (vec![], vec![]);
    for op in Ops::make() {
        let name = op.repr();
        if !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        match op.constant() {
            Some(x) => constants.push((name.to_string(), x)),
            None if op.has_bin() => functions.push((name.to_string(), 2)),
            None => functions.push((name.to_string(), 1)),
        }
    }
    (functions, constants)
}

impl Formula {
    /// Compile `text`; its names must be [`VARIABLES`] or `params` (or a constant such as
    /// `PI`). The text is read by [`syntax`]'s grammar (`-x^2 = -(x^2)`, `2^3^2 = 2^9`,
    /// `1e-9`) and handed to exmex fully parenthesised.
    pub fn compile(text: &str, params: &[String]) -> Result<Formula, FormulaError> {
        let (functions, constants) = vocabulary();
        let tree = syntax::parse(text, &functions).map_err(|e| FormulaError {
            offset: e.offset,
            message: format!("syntax error: {}", e.message),
        })?;
        let known = |n: &str| VARIABLES.contains(&n) || params.iter().any(|p| p == n);
        let constant = |n: &str| {
            (!known(n))
                .then(|| constants.iter().find(|(c, _)| c == n).map(|c| c.1))
                .flatten()
        };
        for (name, offset) in tree.names() {
            if !known(&name) && constant(&name).is_none() {
                return Err(FormulaError {
                    offset,
                    message: format!(
                        "unknown name `{name}` at character {}: neither a variable ({}) nor a declared parameter ({}); declare it under [effects.<name>.params] or use a variable",
                        syntax::column(text, offset),
                        VARIABLES.join(", "),
                        if params.is_empty() { "none".to_string() } else { params.join(", ") }
                    ),
                });
            }
        }
        let expr = FlatEx::<f64, Ops>::parse(&tree.exmex(&constant)).map_err(|e| FormulaError {
            offset: 0,
            message: format!("exmex does not take the formula as read: {}", e.msg()),
        })?;
        if expr.var_names().len() > 32 {
            return Err(FormulaError {
                offset: 0,
                message: "more than 32 names in one expression".into(),
            });
        }
        let slots = slots_of(&expr, params).expect("every name checked above");
        let tape = tape::Tape::compile(&tree, &|n: &str| {
            if let Some(i) = VARIABLES.iter().position(|v| *v == n) {
                return Some(tape::Name::Var(i));
            }
            if let Some(k) = params.iter().position(|p| p == n) {
                return Some(tape::Name::Param(k));
            }
            constant(n).map(tape::Name::Constant)
        });
        let var_used = std::array::from_fn(|i| slots.contains(&Slot::Var(i)));
        Ok(Formula {
            text: text.to_string(),
            tree,
            params: params.to_vec(),
            expr,
            slots,
            tape,
            var_used,
        })
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The expression as parsed: what code generators write from (`export`), never the
    /// text. A name in it is a variable of [`VARIABLES`], else one of the effect's
    /// parameters, else a [`constant`].
    pub fn tree(&self) -> &Node {
        &self.tree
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
            .is_some_and(|i| self.var_used[i])
    }

    /// The value at one sample (NaN where the expression is not defined there): the
    /// tape's value pass where it has one ([`tape`], no allocation; the same value as
    /// [`Formula::value_partials`] gives), else exmex's.
    pub fn eval(&self, vars: &Vars, params: &[f64]) -> f64 {
        if let Some(tape) = &self.tape {
            return tape.value(vars, params);
        }
        let mut buf = [0.0; 32];
        let n = bind(&self.slots, vars, params, &mut buf);
        self.expr.eval(&buf[..n]).unwrap_or(f64::NAN)
    }

    /// [`Formula::value_partials_into`] at every sample of `vars`, for a caller that wants
    /// the partials in the parameters alone (the formula reads none of the variables it
    /// wants partials in): values into `value`, partials into `du` (`params.len()` per
    /// sample, sample after sample), each to the bit what one call per sample gives. The
    /// tape runs over blocks of samples ([`tape::Tape::eval_params_block`]); a sample
    /// where a partial is not finite is done again alone, with its differences. False,
    /// with nothing written, where the formula has no tape or more parameters than its
    /// lanes.
    pub fn param_partials_block(
        &self,
        vars: &[Vars],
        params: &[f64],
        value: &mut [f64],
        du: &mut [f64],
    ) -> bool {
        let Some(tape) = &self.tape else {
            return false;
        };
        if !tape.eval_params_block(vars, params, value, du) {
            return false;
        }
        let k = params.len();
        for (i, x) in vars.iter().enumerate() {
            let d = &mut du[i * k..(i + 1) * k];
            if d.iter().any(|v| !v.is_finite()) {
                let mut dv = [0.0; 7];
                value[i] = self.value_partials_into(x, params, &[false; 7], &mut dv, d);
            }
        }
        true
    }

    /// `d value / d params` at one sample ([`Formula::value_partials`]), when every one
    /// is exact and finite there; `None` leaves that sample to differences.
    pub fn gradient(&self, vars: &Vars, params: &[f64]) -> Option<Vec<f64>> {
        let tape = self.tape.as_ref().filter(|_| params.len() <= tape::LANES)?;
        let mut g = vec![0.0; params.len()];
        tape.eval_into(vars, params, &[None; 7], 0, &mut g);
        g.iter().all(|x| x.is_finite()).then_some(g)
    }

    /// The value at one sample, its partials in the variables `want` marks (0 for the
    /// others) and in every parameter, in one forward-mode pass ([`tape`]: the textbook
    /// rules, a power with a constant exponent differentiated as a power, never through
    /// `ln` of its base). Where an entry is not finite there (`sqrt` at 0, `ln` at 0), or
    /// the formula has no tape or more partials than its lanes, a central difference of
    /// step `1e-6 max(|x|, 1)` stands in, one-sided where the value is not finite on one
    /// side (0 where it is on neither); 0 for a name the formula does not use.
    pub fn value_partials(
        &self,
        vars: &Vars,
        params: &[f64],
        want: &[bool; 7],
    ) -> (f64, Vars, Vec<f64>) {
        let (mut dv, mut du) = ([0.0; 7], vec![0.0; params.len()]);
        let value = self.value_partials_into(vars, params, want, &mut dv, &mut du);
        (value, dv, du)
    }

    /// [`Formula::value_partials`] into `dv` (every entry written) and `du` (as long as
    /// `params`), allocating nothing where the tape's partials are finite: the value.
    pub fn value_partials_into(
        &self,
        vars: &Vars,
        params: &[f64],
        want: &[bool; 7],
        dv: &mut Vars,
        du: &mut [f64],
    ) -> f64 {
        let k = params.len();
        let mut lane = [None; 7];
        let mut next = k;
        for (i, w) in want.iter().enumerate() {
            if *w && self.var_used[i] {
                lane[i] = Some(next);
                next += 1;
            }
        }
        *dv = [0.0; 7];
        let value = match self.tape.as_ref().filter(|_| next <= tape::LANES) {
            Some(tape) => {
                let mut g = [0.0; tape::LANES];
                let value = tape.eval_into(vars, params, &lane, 0, &mut g[..next]);
                for (i, l) in lane.iter().enumerate() {
                    if let Some(l) = l {
                        dv[i] = g[*l];
                    }
                }
                du.iter_mut().zip(g).for_each(|(o, x)| *o = x);
                value
            }
            None => {
                for (l, d) in lane.iter().zip(dv.iter_mut()) {
                    *d = if l.is_some() { f64::NAN } else { 0.0 };
                }
                for (j, d) in du.iter_mut().enumerate() {
                    *d = if self.uses_param(j) { f64::NAN } else { 0.0 };
                }
                self.eval(vars, params)
            }
        };
        // a kink or a pole at this sample, or no tape: differences where no number came
        let at = |x: &Vars, u: &[f64]| self.eval(x, u);
        for (j, d) in du.iter_mut().enumerate() {
            if !d.is_finite() {
                *d = difference(value, params[j], |x| {
                    let mut u = params.to_vec();
                    u[j] = x;
                    at(vars, &u)
                });
            }
        }
        for (i, d) in dv.iter_mut().enumerate() {
            if !d.is_finite() {
                *d = difference(value, vars[i], |x| {
                    let mut v = *vars;
                    v[i] = x;
                    at(&v, params)
                });
            }
        }
        value
    }
}

/// `df/dx` at `x` by a central difference of step `1e-6 max(|x|, 1)`, one-sided where `f`
/// is not finite on one side, 0 where it is on neither (or `f0` is not finite).
fn difference(f0: f64, x: f64, f: impl Fn(f64) -> f64) -> f64 {
    let h = 1e-6 * x.abs().max(1.0);
    let (fp, fm) = (f(x + h), f(x - h));
    match (fp.is_finite(), fm.is_finite(), f0.is_finite()) {
        (true, true, _) => (fp - fm) / (2.0 * h),
        (true, false, true) => (fp - f0) / h,
        (false, true, true) => (f0 - fm) / h,
        _ => 0.0,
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

    /// `d = 2, v = -3, P_c = 0.25, P_t = 4, t = 0.5, stroke = 1, A = 100`, parameters
    /// `a = 2, b = 0.5`.
    const X: Vars = [2.0, -3.0, 0.25, 4.0, 0.5, 1.0, 100.0];

    fn at(text: &str) -> f64 {
        let p = vec!["a".to_string(), "b".to_string()];
        Formula::compile(text, &p)
            .unwrap_or_else(|e| panic!("{text}: {e:?}"))
            .eval(&X, &[2.0, 0.5])
    }

    #[test]
    fn a_table_of_expressions_evaluates_as_written_mathematics_does() {
        // each value worked by hand from the rules of MATLAB, Python and Julia
        let table: &[(&str, f64)] = &[
            // unary minus below ^, above * and /
            ("-2^2", -4.0),
            ("-d^2", -4.0),
            ("(-d)^2", 4.0),
            ("-(v / 3)^2", -1.0),
            ("2 * -d", -4.0),
            ("-d * 3", -6.0),
            ("- -d", 2.0),
            ("+d", 2.0),
            ("exp(-(v / a)^2)", (-2.25f64).exp()),
            // ^ is right-associative and takes a signed exponent
            ("2^3^2", 512.0),
            ("(2^3)^2", 64.0),
            ("2^-1", 0.5),
            ("d^-b", 2f64.powf(-0.5)),
            ("2^-1^2", 0.5),
            // * / and + - left-associative, * above +
            ("8 / 4 / 2", 1.0),
            ("8 - 4 - 2", 2.0),
            ("1 + 2 * 3", 7.0),
            ("(1 + 2) * 3", 9.0),
            ("a * d^2 + b", 8.5),
            ("2 * 3 ^ 2", 18.0),
            // literals
            ("1e-9", 1e-9),
            ("1.0e-9", 1e-9),
            ("1E3", 1000.0),
            ("2.5E3", 2500.0),
            ("2.5e+3", 2500.0),
            (".5", 0.5),
            ("5.", 5.0),
            ("1e-3 * t", 5e-4),
            ("-1e2", -100.0),
            ("0.000001", 1e-6),
            // functions, with a sign or a power on their result
            ("sqrt(A)", 10.0),
            ("-sqrt(A)^2", -100.0),
            ("abs(v)", 3.0),
            ("sgn(v)", -1.0),
            ("signum(0 * v)", 0.0),
            ("min(d, v)", -3.0),
            ("max(P_c, 0)", 0.25),
            ("max(-v, min(d, 1))", 3.0),
            ("min(max(v, -1), 2)^2", 1.0),
            ("ln(exp(2))", 2.0),
            ("tanh(0)", 0.0),
            ("exp(0) + stroke", 2.0),
            // names: variables, parameters, constants, braces
            ("P_t * P_c", 1.0),
            ("{P_c} * 4", 1.0),
            ("2 * PI", std::f64::consts::TAU),
        ];
        for &(text, want) in table {
            let got = at(text);
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{text}: {got}, by hand {want}"
            );
        }
    }

    #[test]
    fn the_tapes_value_is_exmexs_to_rounding() {
        // `eval` takes the tape's value pass; exmex, on the same tree, is the reference
        let p = vec!["a".to_string(), "b".to_string()];
        for text in [
            "-(a + (b - a) * exp(-(v / b)^2)) * sgn(v)",
            "a * abs(v)^1.5 * sgn(v) + b * d^3 - d^16 / 1e4",
            "a * tanh(v / 3) + b * ln(1 + max(P_c, 0)) + sqrt(max(P_t, 0))",
            "min(a * d, b) + max(a, b * v) - A^0.5 * stroke / (t + 1)",
            "2^(a * d) - (d - a)^3 + a^b + signum(v) * 2 * PI",
        ] {
            let f = Formula::compile(text, &p).unwrap();
            for (x, u) in [
                (X, [2.0, 0.5]),
                ([0.0, 4.0, -7.0, 0.0, 3.0, 2.0, 50.0], [1.3, 0.7]),
            ] {
                let mut buf = [0.0; 32];
                let n = bind(&f.slots, &x, &u, &mut buf);
                let want = f.expr.eval(&buf[..n]).unwrap();
                let got = f.eval(&x, &u);
                assert!(
                    (got - want).abs() <= 1e-14 * want.abs().max(1.0),
                    "{text} at {x:?}: tape {got}, exmex {want}"
                );
                // and the value of the partials' pass is the same number
                let (v, _, _) = f.value_partials(&x, &u, &[true; 7]);
                assert_eq!(v.to_bits(), got.to_bits(), "{text}");
            }
        }
    }

    #[test]
    fn the_gradient_follows_the_rewritten_precedence() {
        // d/da of -(d/a)^2 = 2 d^2 / a^3, d/db of b^-1 = -1/b^2
        let p = vec!["a".to_string(), "b".to_string()];
        let f = Formula::compile("-(d / a)^2 + b^-1", &p).unwrap();
        let g = f.gradient(&X, &[2.0, 0.5]).unwrap();
        assert!((g[0] - 2.0 * 4.0 / 8.0).abs() < 1e-12, "{g:?}");
        assert!((g[1] + 4.0).abs() < 1e-12, "{g:?}");
        // at d = 0 exmex's power rule takes ln(0): no gradient rather than a NaN one
        let mut x = X;
        x[0] = 0.0;
        assert_eq!(f.eval(&x, &[2.0, 0.5]), 2.0);
        if let Some(g) = f.gradient(&x, &[2.0, 0.5]) {
            assert!(g.iter().all(|v| v.is_finite()), "{g:?}");
        }
    }

    #[test]
    fn a_parse_error_names_the_token_and_its_column_in_plain_words() {
        let p = vec!["a".to_string()];
        let cases: &[(&str, usize, &str)] = &[
            ("a * ", 4, "found the end of the formula"),
            ("a * * d", 4, "`*` at character 5"),
            ("a d", 2, "`d` at character 3 follows a complete expression"),
            ("a * (d + 1))", 11, "`)` at character 12 closes no `(`"),
            ("a * (d + 1", 4, "`(` at character 5 is never closed"),
            ("2x", 0, "`2x` at character 1 is not a number"),
            (
                "1e-",
                0,
                "`1e-` at character 1 has an exponent without digits",
            ),
            ("1.2.3", 0, "`1.2.3` at character 1 is not a number"),
            ("a # d", 2, "`#` at character 3"),
            ("foo(d)", 0, "unknown function `foo` at character 1"),
            (
                "min(d)",
                0,
                "`min` at character 1 takes 2 arguments, given 1",
            ),
            ("sqrt * d", 0, "`sqrt` at character 1 is a function"),
            ("", 0, "the formula is empty"),
            ("a * w", 4, "unknown name `w` at character 5"),
        ];
        for &(text, offset, says) in cases {
            let e = Formula::compile(text, &p).unwrap_err();
            assert_eq!(e.offset, offset, "{text}: {e:?}");
            assert!(e.message.contains(says), "{text}: {e:?}");
            assert!(!e.message.contains("node"), "{text}: exmex's words: {e:?}");
        }
    }

    #[test]
    fn a_term_undefined_at_a_sample_names_the_part_and_a_guard() {
        let p = vec!["d0".to_string()];
        let f = Formula::compile("3 * sqrt(d - d0) + P_t", &p).unwrap();
        let why = f.explain(&X, &[2.5]);
        assert!(
            why.contains("d = 2 mm") && why.contains("d0 = 2.5"),
            "{why}"
        );
        assert!(why.contains("P_t = 4 kPa") && !why.contains("P_c"), "{why}");
        assert!(why.contains("`sqrt(d - d0)` is NaN"), "{why}");
        assert!(why.contains("`d - d0` = -0.5"), "{why}");
        assert!(why.contains("sqrt(max(d - d0, 0))"), "{why}");
        let f = Formula::compile("ln(P_c - 1)", &[]).unwrap();
        assert!(f.explain(&X, &[]).contains("ln(max(P_c - 1, 1e-9))"));
        let f = Formula::compile("d / (stroke - 1)", &[]).unwrap();
        let why = f.explain(&X, &[]);
        assert!(why.contains("divides by `(stroke - 1)` = 0"), "{why}");
        assert!(why.contains("max("), "{why}");
    }
}
