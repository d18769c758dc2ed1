//! Why a formula is NaN or infinite at one sample: the innermost part of it that fails
//! (its operands finite, itself not), the values it failed on, and a guard that keeps it
//! defined, such as `sqrt(max(x, 0))`.

use super::{vocabulary, Formula, Ops, Vars, VARIABLES};
use crate::effect_file::syntax::{Node, NodeKind};
use exmex::prelude::*;

/// The unit each of [`VARIABLES`] is given in.
const UNITS: [&str; 7] = ["mm", "mm/s", "kPa", "kPa", "s", "", "mm^2"];

/// A value as a message shows it: four decimals in the usual range, else three
/// significant digits in scientific notation.
pub fn shown(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if (1e-2..1e5).contains(&x.abs()) {
        let s = format!("{x:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.3e}")
    }
}

/// NaN, inf or -inf, as a message names it.
fn what(x: f64) -> &'static str {
    if x.is_nan() {
        "NaN"
    } else if x > 0.0 {
        "+inf"
    } else {
        "-inf"
    }
}

impl Formula {
    /// The value of one node of the formula at a sample (NaN where exmex cannot
    /// evaluate it).
    fn node_value(&self, node: &Node, vars: &Vars, params: &[f64]) -> f64 {
        let (_, constants) = vocabulary();
        let value_of = |n: &str| -> Option<f64> {
            if let Some(i) = VARIABLES.iter().position(|v| *v == n) {
                return Some(vars[i]);
            }
            if let Some(k) = self.params.iter().position(|p| p == n) {
                return Some(params.get(k).copied().unwrap_or(f64::NAN));
            }
            constants.iter().find(|(c, _)| c == n).map(|c| c.1)
        };
        let constant = |n: &str| {
            let known = VARIABLES.contains(&n) || self.params.iter().any(|p| p == n);
            (!known).then(|| value_of(n)).flatten()
        };
        let Ok(expr) = FlatEx::<f64, Ops>::parse(&node.exmex(&constant)) else {
            return f64::NAN;
        };
        let values: Vec<f64> = expr
            .var_names()
            .iter()
            .map(|n| value_of(n).unwrap_or(f64::NAN))
            .collect();
        expr.eval(&values).unwrap_or(f64::NAN)
    }

    /// The innermost node that is not finite while its operands are, and their values.
    fn culprit<'n>(
        &self,
        node: &'n Node,
        vars: &Vars,
        params: &[f64],
    ) -> Option<(&'n Node, f64, Vec<f64>)> {
        let value = self.node_value(node, vars, params);
        let kids = node.children();
        for k in &kids {
            if let Some(c) = self.culprit(k, vars, params) {
                return Some(c);
            }
        }
        if value.is_finite() {
            return None;
        }
        let args = kids
            .iter()
            .map(|k| self.node_value(k, vars, params))
            .collect();
        Some((node, value, args))
    }

    /// The variables and parameters the formula uses, with their values at a sample:
    /// `d = 12.3 mm, P_c = -0.004 kPa and d0 = 0.5`.
    pub fn values_text(&self, vars: &Vars, params: &[f64]) -> String {
        let mut parts: Vec<String> = VARIABLES
            .iter()
            .enumerate()
            .filter(|(_, v)| self.uses_var(v))
            .map(|(i, v)| {
                format!("{v} = {} {}", shown(vars[i]), UNITS[i])
                    .trim_end()
                    .to_string()
            })
            .collect();
        parts.extend(
            self.params
                .iter()
                .enumerate()
                .filter(|(k, _)| self.uses_param(*k))
                .map(|(k, p)| {
                    format!(
                        "{p} = {}",
                        shown(params.get(k).copied().unwrap_or(f64::NAN))
                    )
                }),
        );
        parts.join(", ")
    }

    /// Why the formula is NaN or infinite at this sample, and a guard for it: the values
    /// it uses there, the innermost part that fails on finite operands, and how to keep
    /// that part defined.
    pub fn explain(&self, vars: &Vars, params: &[f64]) -> String {
        let values = self.values_text(vars, params);
        let Some((node, value, args)) = self.culprit(&self.tree, vars, params) else {
            return format!(
                "with {values} it is {}; guard the arguments that leave their domain, e.g. with max(x, 0)",
                what(self.eval(vars, params))
            );
        };
        let text = node.text(&self.text);
        let arg = |i: usize| node.children()[i].text(&self.text);
        let why = match &node.kind {
            NodeKind::Name(n) if VARIABLES.contains(&n.as_str()) => format!(
                "the variable `{n}` is itself {} there (the model is undefined at this sample)",
                what(value)
            ),
            NodeKind::Name(n) => format!("the parameter `{n}` is {}", what(value)),
            NodeKind::Call(f, _) if matches!(f.as_str(), "sqrt") && args[0] < 0.0 => format!(
                "`{text}` is {}: its argument `{}` = {} is below 0; guard it, e.g. {f}(max({}, 0))",
                what(value), arg(0), shown(args[0]), arg(0)
            ),
            NodeKind::Call(f, _)
                if matches!(f.as_str(), "ln" | "log" | "log2" | "log10") && args[0] <= 0.0 =>
            {
                format!(
                    "`{text}` is {}: its argument `{}` = {} is not above 0; guard it, e.g. {f}(max({}, 1e-9))",
                    what(value), arg(0), shown(args[0]), arg(0)
                )
            }
            NodeKind::Call(f, _) if f == "exp" => format!(
                "`{text}` overflows: its argument `{}` = {} is above 709; bound it, e.g. exp(min({}, 700))",
                arg(0), shown(args[0]), arg(0)
            ),
            NodeKind::Bin('/', ..) if args[1] == 0.0 => format!(
                "`{text}` is {}: it divides by `{}` = 0; guard it, e.g. {} / max({}, 1e-9)",
                what(value), arg(1), arg(0), arg(1)
            ),
            NodeKind::Bin('^', ..) if args[0] < 0.0 && args[1].fract() != 0.0 => format!(
                "`{text}` is {}: it raises `{}` = {} (below 0) to the non-integer power {}; guard it, e.g. max({}, 0)^{}",
                what(value), arg(0), shown(args[0]), shown(args[1]), arg(0), arg(1)
            ),
            _ => format!(
                "`{text}` is {}{}; guard its argument{}, e.g. with max(x, 0) or min(x, c)",
                what(value),
                if args.is_empty() {
                    String::new()
                } else {
                    let shown_args: Vec<String> = (0..args.len())
                        .map(|i| format!("`{}` = {}", arg(i), shown(args[i])))
                        .collect();
                    format!(" with {}", shown_args.join(" and "))
                },
                if args.len() == 1 { "" } else { "s" }
            ),
        };
        format!("with {values}, {why}")
    }
}
