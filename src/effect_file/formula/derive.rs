//! Symbolic partial derivatives of a parsed formula ([`Node`]), so that a fit's Jacobian
//! columns come from the formula itself rather than from differences. The rules are the
//! textbook ones, written so that a power with an exponent that does not depend on the
//! name is differentiated as a power, never through `ln` of its base:
//!
//! ```text
//! d(a^c)   = c a^(c-1) da                 c free of x
//! d(c^b)   = c^b ln(c) db                 c free of x
//! d(a^b)   = a^b (db ln(a) + b da / a)    both depend on x
//! d|a|     = sgn(a) da        d sqrt(a) = da / (2 sqrt(a))     d ln(a) = da / a
//! d tanh a = (1 - tanh(a)^2) da           d sgn(a) = 0 (a kink: 0 away from it)
//! d min(a, b) = (da + db)/2 - sgn(a - b)(da - db)/2, max with + (the mean at a tie)
//! ```
//!
//! Functions without a rule here give no derivative (None): the caller differences.

use super::super::syntax::{Node, NodeKind};

fn node(kind: NodeKind) -> Node {
    Node {
        kind,
        start: 0,
        end: 0,
    }
}

fn num(x: f64) -> Node {
    if x < 0.0 {
        node(NodeKind::Neg(Box::new(num(-x))))
    } else {
        node(NodeKind::Num(x))
    }
}

fn is_num(n: &Node, x: f64) -> bool {
    matches!(n.kind, NodeKind::Num(v) if v == x)
}

fn neg(a: Node) -> Node {
    if is_num(&a, 0.0) {
        a
    } else {
        node(NodeKind::Neg(Box::new(a)))
    }
}

fn bin(op: char, a: Node, b: Node) -> Node {
    match op {
        '+' if is_num(&a, 0.0) => b,
        '+' | '-' if is_num(&b, 0.0) => a,
        '-' if is_num(&a, 0.0) => neg(b),
        '*' if is_num(&a, 0.0) || is_num(&b, 0.0) => num(0.0),
        '*' if is_num(&a, 1.0) => b,
        '*' | '/' if is_num(&b, 1.0) => a,
        '/' if is_num(&a, 0.0) => num(0.0),
        _ => node(NodeKind::Bin(op, Box::new(a), Box::new(b))),
    }
}

fn call(f: &str, args: Vec<Node>) -> Node {
    node(NodeKind::Call(f.to_string(), args))
}

/// Whether `n` uses the name `x`.
fn uses(n: &Node, x: &str) -> bool {
    n.names().iter().any(|(m, _)| m == x)
}

/// `d n / d x` as a tree, None where `n` calls a function without a rule here.
pub fn derive(n: &Node, x: &str) -> Option<Node> {
    if !uses(n, x) {
        return Some(num(0.0));
    }
    Some(match &n.kind {
        NodeKind::Num(_) => num(0.0),
        NodeKind::Name(m) => num(if m == x { 1.0 } else { 0.0 }),
        NodeKind::Neg(a) => neg(derive(a, x)?),
        NodeKind::Bin(op, a, b) => {
            let (a, b) = (a.as_ref(), b.as_ref());
            let (da, db) = (derive(a, x)?, derive(b, x)?);
            match op {
                '+' | '-' => bin(*op, da, db),
                '*' => bin('+', bin('*', da, b.clone()), bin('*', a.clone(), db)),
                // (da b - a db) / b^2
                '/' => bin(
                    '/',
                    bin('-', bin('*', da, b.clone()), bin('*', a.clone(), db)),
                    bin('^', b.clone(), num(2.0)),
                ),
                '^' if !uses(b, x) => {
                    // c a^(c-1) da
                    let c1 = bin('-', b.clone(), num(1.0));
                    bin('*', bin('*', b.clone(), bin('^', a.clone(), c1)), da)
                }
                '^' if !uses(a, x) => {
                    bin('*', bin('*', n.clone(), call("ln", vec![a.clone()])), db)
                }
                '^' => bin(
                    '*',
                    n.clone(),
                    bin(
                        '+',
                        bin('*', db, call("ln", vec![a.clone()])),
                        bin('/', bin('*', b.clone(), da), a.clone()),
                    ),
                ),
                _ => return None,
            }
        }
        NodeKind::Call(f, args) => match (f.as_str(), args.as_slice()) {
            ("abs", [a]) => bin('*', call("sgn", vec![a.clone()]), derive(a, x)?),
            ("sqrt", [a]) => bin(
                '/',
                derive(a, x)?,
                bin('*', num(2.0), call("sqrt", vec![a.clone()])),
            ),
            ("exp", [a]) => bin('*', n.clone(), derive(a, x)?),
            ("ln", [a]) => bin('/', derive(a, x)?, a.clone()),
            ("tanh", [a]) => bin(
                '*',
                bin('-', num(1.0), bin('^', n.clone(), num(2.0))),
                derive(a, x)?,
            ),
            ("sgn" | "signum", [_]) => num(0.0),
            (m @ ("min" | "max"), [a, b]) => {
                let (da, db) = (derive(a, x)?, derive(b, x)?);
                let mean = bin('/', bin('+', da.clone(), db.clone()), num(2.0));
                let half = bin(
                    '/',
                    bin(
                        '*',
                        call("sgn", vec![bin('-', a.clone(), b.clone())]),
                        bin('-', da, db),
                    ),
                    num(2.0),
                );
                bin(if m == "max" { '+' } else { '-' }, mean, half)
            }
            _ => return None,
        },
    })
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
    fn symbolic_partials_match_central_differences() {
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
        let (dv, du) = f.partials(&X, &[3.0]);
        assert!((du[0] - 0.0625 / 100.0).abs() < 1e-15, "{du:?}");
        assert!((dv[2] - 3.0 * 2.0 * 0.25 / 100.0).abs() < 1e-15, "{dv:?}");
        assert!((dv[6] + 3.0 * 0.0625 / 1e4).abs() < 1e-15, "{dv:?}");
        assert_eq!(dv[0], 0.0);
    }
}

#[cfg(test)]
mod tape_tests {
    use super::super::{Formula, Vars};

    /// The one-pass tape gives the symbolic partials' values, in the parameters and the
    /// variables asked for.
    #[test]
    fn the_tape_agrees_with_the_symbolic_partials() {
        let p = vec!["a".to_string(), "b".to_string()];
        let x: Vars = [2.0, -3.0, 0.25, 4.0, 0.5, 1.0, 100.0];
        let want = [false, false, true, true, false, false, true];
        for text in [
            "-(a + (b - a) * exp(-(v / b)^2)) * sgn(v)",
            "a * abs(v)^b * sgn(v) + P_c * A / 100",
            "a * tanh(P_c / b) - sqrt(A) * ln(P_t)",
            "min(a * P_c, b) + max(a, b * v) + 2^(a * d) - (d - a)^3 / P_t",
        ] {
            let f = Formula::compile(text, &p).unwrap();
            let u = [1.3, 0.7];
            let (v, dv, du) = f.value_partials(&x, &u, &want);
            assert!(
                (v - f.eval(&x, &u)).abs() <= 1e-12 * v.abs().max(1.0),
                "{text}"
            );
            let (sv, su) = f.partials(&x, &u);
            for k in 0..2 {
                assert!(
                    (du[k] - su[k]).abs() <= 1e-9 * su[k].abs().max(1.0),
                    "{text} u{k}"
                );
            }
            for i in [2, 3, 6] {
                assert!(
                    (dv[i] - sv[i]).abs() <= 1e-9 * sv[i].abs().max(1.0),
                    "{text} var {i}"
                );
            }
        }
    }
}
