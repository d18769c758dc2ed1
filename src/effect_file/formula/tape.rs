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

type Slot<const N: usize> = (f64, [f64; N]);

impl Tape {
    /// The tape of `tree`, `name` resolving its names; None where it calls a function
    /// without a rule here, or needs a deeper stack than [`DEPTH`].
    pub fn compile(tree: &Node, name: &impl Fn(&str) -> Option<Name>) -> Option<Tape> {
        let mut ops = vec![];
        push(tree, name, &mut ops)?;
        let (mut depth, mut peak) = (0usize, 0usize);
        for op in &ops {
            match op {
                Op::Num(_) | Op::Var(_) | Op::Param(_) => depth += 1,
                Op::Bin(_) | Op::Min | Op::Max => depth -= 1,
                Op::Neg | Op::Call(_) => {}
            }
            peak = peak.max(depth);
        }
        (peak <= DEPTH).then_some(Tape { ops, peak })
    }

    /// The value at one sample and its partials in the lanes: lane `l` is variable
    /// `var_lane[i] = Some(l)` or parameter `k` at lane `param_lane + k`.
    pub fn eval(
        &self,
        vars: &[f64; 7],
        params: &[f64],
        var_lane: &[Option<usize>; 7],
        param_lane: usize,
    ) -> (f64, Vec<f64>) {
        let lanes = (var_lane.iter().flatten().map(|l| l + 1))
            .chain(std::iter::once(param_lane + params.len()))
            .max()
            .unwrap_or(0);
        fn out<const N: usize>(s: Slot<N>, n: usize) -> (f64, Vec<f64>) {
            (s.0, s.1[..n].to_vec())
        }
        match lanes {
            0..=4 => out(self.run::<4>(vars, params, var_lane, param_lane), lanes),
            5..=8 => out(self.run::<8>(vars, params, var_lane, param_lane), lanes),
            _ => out(self.run::<LANES>(vars, params, var_lane, param_lane), lanes),
        }
    }

    fn run<const N: usize>(
        &self,
        vars: &[f64; 7],
        params: &[f64],
        var_lane: &[Option<usize>; 7],
        param_lane: usize,
    ) -> Slot<N> {
        let mut stack: Vec<Slot<N>> = Vec::with_capacity(self.peak);
        for op in &self.ops {
            let top = stack.len();
            match *op {
                Op::Num(x) => stack.push((x, [0.0; N])),
                Op::Var(i) => {
                    let mut g = [0.0; N];
                    if let Some(l) = var_lane[i].filter(|l| *l < N) {
                        g[l] = 1.0;
                    }
                    stack.push((vars[i], g));
                }
                Op::Param(k) => {
                    let mut g = [0.0; N];
                    if param_lane + k < N {
                        g[param_lane + k] = 1.0;
                    }
                    stack.push((params.get(k).copied().unwrap_or(f64::NAN), g));
                }
                Op::Neg => {
                    let a = &mut stack[top - 1];
                    a.0 = -a.0;
                    a.1.iter_mut().for_each(|d| *d = -*d);
                }
                Op::Call(f) => {
                    let a = &mut stack[top - 1];
                    let (v, d) = match f {
                        F1::Abs => (a.0.abs(), sgn(a.0)),
                        F1::Sqrt => {
                            let s = a.0.sqrt();
                            (s, 0.5 / s)
                        }
                        F1::Exp => {
                            let e = a.0.exp();
                            (e, e)
                        }
                        F1::Ln => (a.0.ln(), 1.0 / a.0),
                        F1::Tanh => {
                            let t = a.0.tanh();
                            (t, 1.0 - t * t)
                        }
                        F1::Sgn => (sgn(a.0), 0.0),
                    };
                    a.0 = v;
                    a.1.iter_mut()
                        .for_each(|g| *g = if *g == 0.0 { 0.0 } else { *g * d });
                }
                Op::Bin(_) | Op::Min | Op::Max => {
                    let b = stack.pop().expect("a compiled tape");
                    let a = stack.last_mut().expect("a compiled tape");
                    binary(*op, a, &b);
                }
            }
        }
        stack[0]
    }
}

/// `x^y`, by repeated products where `y` is a small integer (the same value to rounding).
fn pow(x: f64, y: f64) -> f64 {
    if y == y.trunc() && y.abs() <= 16.0 {
        x.powi(y as i32)
    } else {
        x.powf(y)
    }
}

/// `a op b` into `a`.
fn binary<const N: usize>(op: Op, a: &mut Slot<N>, b: &Slot<N>) {
    let (x, y) = (a.0, b.0);
    let lanes = a.1.iter_mut().zip(&b.1);
    match op {
        Op::Bin('+') => {
            a.0 = x + y;
            lanes.for_each(|(p, q)| *p += q);
        }
        Op::Bin('-') => {
            a.0 = x - y;
            lanes.for_each(|(p, q)| *p -= q);
        }
        Op::Bin('*') => {
            a.0 = x * y;
            lanes.for_each(|(p, q)| *p = mul(*p, y) + mul(x, *q));
        }
        Op::Bin('/') => {
            a.0 = x / y;
            lanes.for_each(|(p, q)| *p = mul(*p, 1.0 / y) - mul(x / (y * y), *q));
        }
        Op::Bin(_) => {
            // `^`: a power of a constant exponent by the power rule alone
            let v = pow(x, y);
            let exponent_moves = b.1.iter().any(|q| *q != 0.0);
            a.0 = v;
            if exponent_moves {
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
            a.0 = if matches!(op, Op::Min) {
                x.min(y)
            } else {
                x.max(y)
            };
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
            ops.push(Op::Bin(*op));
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
