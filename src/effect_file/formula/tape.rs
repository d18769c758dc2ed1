//! A formula as a postfix tape evaluated in forward mode: the value and its partials in
//! the parameters and a few variables in one pass, as a fit needs them at every sample
//! of every iteration. The rules are the textbook ones, a power whose exponent does not
//! move differentiated as a power, never through `ln` of its base:
//!
//! ```text
//! d(a^c)   = c a^(c-1) da                 d(a^b) = a^b (db ln(a) + b da / a)
//! d|a|     = sgn(a) da        d sqrt(a) = da / (2 sqrt(a))     d ln(a) = da / a
//! d tanh a = (1 - tanh(a)^2) da           d sgn(a) = 0 (a kink: 0 away from it)
//! d min(a, b) = da where a < b, db where b < a, their mean at a tie (max alike)
//! ```
//!
//! The values are the arithmetic exmex runs on the same tree (`powf`, or repeated
//! products for a small integer exponent, the same to rounding; `f64::min`; PHYSICS.md's
//! `sgn`).

mod block;

use super::super::syntax::{Node, NodeKind};
use crate::effect::sgn;

/// At most this many partials in one pass.
pub const LANES: usize = 16;
/// At most this deep a stack.
const DEPTH: usize = 32;

#[derive(Debug, Clone, Copy)]
enum F1 {
    Abs,
    Sqrt,
    Exp,
    Ln,
    Tanh,
    Sgn,
}

#[derive(Debug, Clone, Copy)]
enum Op {
    Num(f64),
    /// `VARIABLES[i]`
    Var(usize),
    /// parameter `i`
    Param(usize),
    Neg,
    Bin(char),
    /// `a^c` of a constant exponent `c` (a number of the formula, folded in when
    /// compiled): `c`, and [`small_integer`] of `c` and of `c - 1`
    PowConst(f64, Option<i32>, Option<i32>),
    Call(F1),
    Min,
    Max,
}

/// A compiled tape.
#[derive(Debug, Clone)]
pub struct Tape {
    ops: Vec<Op>,
    /// the deepest the stack goes
    peak: usize,
}

/// What a name stands for, for [`Tape::compile`].
pub enum Name {
    /// `VARIABLES[i]`
    Var(usize),
    /// parameter `i`
    Param(usize),
    /// a constant
    Constant(f64),
}

impl Tape {
    /// The tape of `tree`, `name` resolving its names; None where it calls a function
    /// without a rule here, or needs a deeper stack than [`DEPTH`]. A power of a number
    /// (`x^2`) becomes one op that knows its exponent.
    pub fn compile(tree: &Node, name: &impl Fn(&str) -> Option<Name>) -> Option<Tape> {
        let mut ops = vec![];
        push(tree, name, &mut ops)?;
        let (mut depth, mut peak) = (0usize, 0usize);
        for op in &ops {
            match op {
                Op::Num(_) | Op::Var(_) | Op::Param(_) => depth += 1,
                Op::Bin(_) | Op::Min | Op::Max => depth -= 1,
                Op::Neg | Op::Call(_) | Op::PowConst(..) => {}
            }
            peak = peak.max(depth);
        }
        (peak <= DEPTH).then_some(Tape { ops, peak })
    }

    /// The value at one sample, and its partials in the lanes into `grad` (as many
    /// lanes as `grad` is long, at most [`LANES`]): lane `l` is variable `i` where
    /// `var_lane[i] = Some(l)`, or parameter `k` at lane `param_lane + k`. Nothing is
    /// allocated: the stack is an array as deep as the tape's and as wide as the lanes.
    pub fn eval_into(
        &self,
        vars: &[f64; 7],
        params: &[f64],
        var_lane: &[Option<usize>; 7],
        param_lane: usize,
        grad: &mut [f64],
    ) -> f64 {
        fn out<const N: usize>((v, g): (f64, [f64; N]), grad: &mut [f64]) -> f64 {
            grad.iter_mut().zip(g).for_each(|(o, x)| *o = x);
            v
        }
        let a = (vars, params, var_lane, param_lane);
        match (grad.len(), self.peak <= 8) {
            (0..=4, true) => out(self.run::<4, 8>(a), grad),
            (0..=4, false) => out(self.run::<4, DEPTH>(a), grad),
            (5..=8, true) => out(self.run::<8, 8>(a), grad),
            (5..=8, false) => out(self.run::<8, DEPTH>(a), grad),
            (_, true) => out(self.run::<LANES, 8>(a), grad),
            (_, false) => out(self.run::<LANES, DEPTH>(a), grad),
        }
    }

    /// The value at one sample alone, by the same arithmetic as [`Tape::eval_into`]'s.
    pub fn value(&self, vars: &[f64; 7], params: &[f64]) -> f64 {
        let mut stack = [0.0f64; DEPTH];
        let mut top = 0usize;
        for op in &self.ops {
            match *op {
                Op::Num(x) => {
                    stack[top] = x;
                    top += 1;
                }
                Op::Var(i) => {
                    stack[top] = vars[i];
                    top += 1;
                }
                Op::Param(k) => {
                    stack[top] = params.get(k).copied().unwrap_or(f64::NAN);
                    top += 1;
                }
                Op::Neg => stack[top - 1] = -stack[top - 1],
                Op::PowConst(c, n, _) => stack[top - 1] = pow_const(stack[top - 1], c, n),
                Op::Call(f) => stack[top - 1] = call(f, stack[top - 1]).0,
                Op::Bin(_) | Op::Min | Op::Max => {
                    top -= 1;
                    stack[top - 1] = binary_value(*op, stack[top - 1], stack[top]);
                }
            }
        }
        stack[0]
    }

    /// The pass of [`Tape::eval_into`] on `N` lanes and a stack `D` deep: the value and
    /// its partials. A slot without partials (`live` false) skips the lanes' arithmetic
    /// and its lanes are not read (they count as 0s); where one operand has partials the
    /// other's are 0s, as the textbook rules take them. The stack is held as columns
    /// (values, `live`, partials) and worked in place, so a pass copies no slot.
    fn run<const N: usize, const D: usize>(
        &self,
        (vars, params, var_lane, param_lane): (&[f64; 7], &[f64], &[Option<usize>; 7], usize),
    ) -> (f64, [f64; N]) {
        let mut val = [0.0f64; D];
        let mut live = [false; D];
        let mut g = [[0.0f64; N]; D];
        let mut top = 0usize;
        for op in &self.ops {
            // a leaf: its value, and the lane its partial is 1 in
            let leaf = match *op {
                Op::Num(x) => Some((x, None)),
                Op::Var(i) => Some((vars[i], var_lane[i])),
                Op::Param(k) => Some((
                    params.get(k).copied().unwrap_or(f64::NAN),
                    Some(param_lane + k),
                )),
                _ => None,
            };
            if let Some((v, lane)) = leaf {
                val[top] = v;
                live[top] = match lane.filter(|l| *l < N) {
                    Some(l) => {
                        g[top] = [0.0; N];
                        g[top][l] = 1.0;
                        true
                    }
                    None => false,
                };
                top += 1;
                continue;
            }
            match *op {
                Op::Neg => {
                    let a = top - 1;
                    val[a] = -val[a];
                    if live[a] {
                        g[a].iter_mut().for_each(|d| *d = -*d);
                    }
                }
                Op::PowConst(c, n, n1) => {
                    let a = top - 1;
                    let x = val[a];
                    val[a] = pow_const(x, c, n);
                    if live[a] {
                        // the power rule, as `^` takes a constant exponent
                        let d = c * pow_const(x, c - 1.0, n1);
                        g[a].iter_mut().for_each(|p| *p = mul(d, *p));
                    }
                }
                Op::Call(f) => {
                    let a = top - 1;
                    let (v, d) = call(f, val[a]);
                    val[a] = v;
                    if live[a] {
                        g[a].iter_mut()
                            .for_each(|g| *g = if *g == 0.0 { 0.0 } else { *g * d });
                    }
                }
                Op::Bin(_) | Op::Min | Op::Max => {
                    top -= 1;
                    let (a, b) = (top - 1, top);
                    if live[a] || live[b] {
                        if !live[a] {
                            g[a] = [0.0; N];
                        }
                        live[a] = true;
                        let (lo, hi) = g.split_at_mut(b);
                        let q = if live[b] { &hi[0] } else { &[0.0; N] };
                        val[a] = binary(*op, val[a], val[b], &mut lo[a], q);
                    } else {
                        val[a] = binary_value(*op, val[a], val[b]);
                    }
                }
                Op::Num(_) | Op::Var(_) | Op::Param(_) => unreachable!("leaves are pushed above"),
            }
        }
        (val[0], if live[0] { g[0] } else { [0.0; N] })
    }
}

/// `f(a)` and `df/da` at `a`.
#[inline(always)]
fn call(f: F1, a: f64) -> (f64, f64) {
    match f {
        F1::Abs => (a.abs(), sgn(a)),
        F1::Sqrt => {
            let s = a.sqrt();
            (s, 0.5 / s)
        }
        F1::Exp => {
            let e = a.exp();
            (e, e)
        }
        F1::Ln => (a.ln(), 1.0 / a),
        F1::Tanh => {
            let t = a.tanh();
            (t, 1.0 - t * t)
        }
        F1::Sgn => (sgn(a), 0.0),
    }
}

/// The value of `x op y`.
#[inline(always)]
fn binary_value(op: Op, x: f64, y: f64) -> f64 {
    match op {
        Op::Bin('+') => x + y,
        Op::Bin('-') => x - y,
        Op::Bin('*') => x * y,
        Op::Bin('/') => x / y,
        Op::Bin(_) => pow(x, y),
        Op::Min => x.min(y),
        Op::Max => x.max(y),
        _ => unreachable!("binary ops only"),
    }
}

/// `x^y`, by repeated products where `y` is a small integer (the same value to rounding).
fn pow(x: f64, y: f64) -> f64 {
    pow_const(x, y, small_integer(y))
}

/// `y` as an `i32` where it is an integer of at most 16 in size.
fn small_integer(y: f64) -> Option<i32> {
    (y == y.trunc() && y.abs() <= 16.0).then_some(y as i32)
}

/// [`pow`] of `x` and `y`, `n` being [`small_integer`] of `y`.
#[inline]
fn pow_const(x: f64, y: f64, n: Option<i32>) -> f64 {
    match n {
        Some(n) => powi(x, n),
        None => x.powf(y),
    }
}

/// `x^n` by repeated squaring, the arithmetic of `f64::powi` at a run-time exponent
/// (compiler-builtins' `__powidf2`, the same value to the bit) without its call.
#[inline]
fn powi(mut x: f64, n: i32) -> f64 {
    let mut k = n.unsigned_abs();
    let mut r = 1.0;
    loop {
        if k & 1 != 0 {
            r *= x;
        }
        k >>= 1;
        if k == 0 {
            break;
        }
        x *= x;
    }
    if n < 0 {
        1.0 / r
    } else {
        r
    }
}

/// `x op y`, returned, and its partials into `p` (`x`'s, on entry; `q` are `y`'s).
fn binary<const N: usize>(op: Op, x: f64, y: f64, p: &mut [f64; N], q: &[f64; N]) -> f64 {
    let v = binary_value(op, x, y);
    let lanes = p.iter_mut().zip(q);
    match op {
        Op::Bin('+') => lanes.for_each(|(p, q)| *p += q),
        Op::Bin('-') => lanes.for_each(|(p, q)| *p -= q),
        Op::Bin('*') => lanes.for_each(|(p, q)| *p = mul(*p, y) + mul(x, *q)),
        Op::Bin('/') => lanes.for_each(|(p, q)| *p = mul(*p, 1.0 / y) - mul(x / (y * y), *q)),
        Op::Bin(_) => {
            // `^`: a power of a constant exponent by the power rule alone
            if q.iter().any(|q| *q != 0.0) {
                let ln = x.ln();
                lanes.for_each(|(p, q)| *p = mul(v, mul(*q, ln) + mul(y / x, *p)));
            } else {
                let d = y * pow(x, y - 1.0);
                lanes.for_each(|(p, _)| *p = mul(d, *p));
            }
        }
        Op::Min | Op::Max => {
            let pick_a = match op {
                Op::Min => x < y,
                _ => x > y,
            };
            let tie = x == y;
            lanes.for_each(|(p, q)| {
                *p = if tie {
                    0.5 * (*p + q)
                } else if pick_a {
                    *p
                } else {
                    *q
                }
            });
        }
        _ => unreachable!("binary ops only"),
    }
    v
}

/// `a b` with `0 x = 0` for any `x` (a lane the value does not depend on stays 0 where
/// the other factor is infinite, as a symbolic derivative leaves it out).
fn mul(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        0.0
    } else {
        a * b
    }
}

fn push(n: &Node, name: &impl Fn(&str) -> Option<Name>, ops: &mut Vec<Op>) -> Option<()> {
    match &n.kind {
        NodeKind::Num(x) => ops.push(Op::Num(*x)),
        NodeKind::Name(s) => ops.push(match name(s)? {
            Name::Var(i) => Op::Var(i),
            Name::Param(k) => Op::Param(k),
            Name::Constant(x) => Op::Num(x),
        }),
        NodeKind::Neg(a) => {
            push(a, name, ops)?;
            ops.push(Op::Neg);
        }
        NodeKind::Bin(op, a, b) => {
            push(a, name, ops)?;
            push(b, name, ops)?;
            match (*op, ops.last()) {
                ('^', Some(&Op::Num(c))) => {
                    ops.pop();
                    ops.push(Op::PowConst(c, small_integer(c), small_integer(c - 1.0)));
                }
                _ => ops.push(Op::Bin(*op)),
            }
        }
        NodeKind::Call(f, args) => {
            for a in args {
                push(a, name, ops)?;
            }
            ops.push(match (f.as_str(), args.len()) {
                ("abs", 1) => Op::Call(F1::Abs),
                ("sqrt", 1) => Op::Call(F1::Sqrt),
                ("exp", 1) => Op::Call(F1::Exp),
                ("ln", 1) => Op::Call(F1::Ln),
                ("tanh", 1) => Op::Call(F1::Tanh),
                ("sgn" | "signum", 1) => Op::Call(F1::Sgn),
                ("min", 2) => Op::Min,
                ("max", 2) => Op::Max,
                _ => return None,
            });
        }
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::super::{Formula, Vars};

    /// `d = 2, v = -3, P_c = 0.25, P_t = 4, t = 0.5, stroke = 1, A = 100`.
    const X: Vars = [2.0, -3.0, 0.25, 4.0, 0.5, 1.0, 100.0];

    fn central(f: &Formula, x: &Vars, u: &[f64], k: usize) -> f64 {
        let h = 1e-6 * u[k].abs().max(1.0);
        let (mut a, mut b) = (u.to_vec(), u.to_vec());
        a[k] += h;
        b[k] -= h;
        (f.eval(x, &a) - f.eval(x, &b)) / (2.0 * h)
    }

    #[test]
    fn the_inline_power_is_powi_to_the_bit() {
        for n in -16..=16 {
            for x in [
                0.0,
                -0.0,
                1e-300,
                0.3,
                -1.7,
                2.5,
                -3.25,
                1e10,
                f64::INFINITY,
                f64::NAN,
            ] {
                let (a, b) = (super::powi(x, n), x.powi(n));
                assert!(
                    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                    "{x}^{n}"
                );
            }
        }
    }

    /// The block pass gives every sample what one pass per sample gives, to the bit:
    /// values, partials, and the differences where a partial is not finite (a kink at
    /// `v = 0`, `sqrt` and `ln` at 0), blocks and a ragged tail alike.
    #[test]
    fn a_block_is_the_samples_one_by_one() {
        let p = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let vars: Vec<Vars> = (0..37)
            .map(|i| {
                let x = i as f64;
                let v = if i % 9 == 0 {
                    0.0
                } else {
                    (x * 0.11).cos() * 12.0 - 1.0
                };
                let d = if i % 7 == 0 {
                    0.0
                } else {
                    (x * 0.37).sin().abs() * 3.0
                };
                [d, v, 0.0, 0.0, x * 0.01, (i % 4) as f64, 0.0]
            })
            .collect();
        for text in [
            "-(a + (b - a) * exp(-(v / c)^2)) * sgn(v)",
            "a * abs(v)^b * sgn(v)",
            "a * sqrt(d) + b^c * t - c / (1 + v^2)",
            "a * ln(d) + min(a * d, b) + max(a, b * v) + d^0.5 + (t - b)^-2",
            "-a^2 + 2^3^b + c * stroke",
            "3 + t",
        ] {
            let f = Formula::compile(text, &p).unwrap();
            let u = [0.4, 1.6, 2.0];
            let (mut v, mut g) = (vec![0.0; vars.len()], vec![0.0; 3 * vars.len()]);
            assert!(f.param_partials_block(&vars, &u, &mut v, &mut g), "{text}");
            for (i, x) in vars.iter().enumerate() {
                let (mut dv, mut du) = ([0.0; 7], [0.0; 3]);
                let w = f.value_partials_into(x, &u, &[false; 7], &mut dv, &mut du);
                let same =
                    |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
                assert!(same(w, v[i]), "{text} at sample {i}: {w} against {}", v[i]);
                for k in 0..3 {
                    assert!(
                        same(du[k], g[3 * i + k]),
                        "{text} d/du{k} at {i}: {} against {}",
                        du[k],
                        g[3 * i + k]
                    );
                }
            }
        }
    }

    #[test]
    fn the_partials_match_central_differences() {
        let p = vec!["a".to_string(), "b".to_string()];
        for text in [
            "-(a + (b - a) * exp(-(v / b)^2)) * sgn(v)",
            "a * abs(v)^b * sgn(v)",
            "a * tanh(v / b)",
            "a * sqrt(max(P_c + b, 0))",
            "a * ln(1 + b * P_t)",
            "min(a * d, b) + max(a, b * v)",
            "a^b + b / (a + d)",
            "2^(a * d) - (d - a)^3",
        ] {
            let f = Formula::compile(text, &p).unwrap();
            let u = [1.3, 0.7];
            let g = f.gradient(&X, &u).unwrap_or_else(|| panic!("{text}"));
            for k in 0..2 {
                let c = central(&f, &X, &u, k);
                assert!(
                    (g[k] - c).abs() <= 1e-6 * c.abs().max(1.0),
                    "{text} d/du{k}: {} against {c}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn a_constant_power_of_a_negative_or_zero_base_has_a_derivative() {
        let p = vec!["vs".to_string()];
        let f = Formula::compile("exp(-(v / vs)^2)", &p).unwrap();
        for v in [-3.0, 0.0, 2.0] {
            let mut x = X;
            x[1] = v;
            let g = f.gradient(&x, &[4.0]).expect("a finite derivative");
            let want = central(&f, &x, &[4.0], 0);
            assert!((g[0] - want).abs() < 1e-8, "v = {v}: {g:?} against {want}");
        }
    }

    #[test]
    fn variables_have_partials_too() {
        let p = vec!["k".to_string()];
        let f = Formula::compile("k * P_c^2 / A", &p).unwrap();
        let (_, dv, du) = f.value_partials(&X, &[3.0], &[true; 7]);
        assert!((du[0] - 0.0625 / 100.0).abs() < 1e-15, "{du:?}");
        assert!((dv[2] - 3.0 * 2.0 * 0.25 / 100.0).abs() < 1e-15, "{dv:?}");
        assert!((dv[6] + 3.0 * 0.0625 / 1e4).abs() < 1e-15, "{dv:?}");
        assert_eq!(dv[0], 0.0);
    }
}
