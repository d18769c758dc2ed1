//! A user effect's formula written as C, MATLAB or Python code, from its parsed
//! expression tree ([`Node`]), never from its text: every node becomes fully
//! parenthesised code, a number a literal that reads back to the same double, a name the
//! identifier the caller gives it (a checked one, [`ident`]), and a function the
//! target's own (the table in [`call`]). Nothing of the effect file reaches the code
//! but numbers and checked identifiers.
//!
//! The semantics are the library's (`exmex` on `f64`): `a^b` is IEEE `pow` (NaN for a
//! negative base and a non-integer exponent, as MATLAB's complex result is mapped back
//! to), `sgn(0) = 0`, `min`/`max` ignore a NaN argument (C `fmin`, MATLAB `min`),
//! `round` rounds half away from zero, `ln` and `log` are the natural logarithm.

use super::num;
use crate::effect_file::syntax::{Node, NodeKind};
use crate::{Error, Result};

/// The language code is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lang {
    /// C99; `float` writes `sqrtf`, `powf`, ... and literals through the prelude's `L_`
    C {
        /// single precision
        float: bool,
    },
    /// MATLAB (and Octave): elementwise operators, `real_` around what MATLAB makes
    /// complex
    Matlab,
    /// Python: the operations of `u`, the backend's user operations (`_user_ops`), and
    /// the sign `_sgn(o, x, w)` smoothed over the width `w`
    Python,
}

/// Keywords (and reserved words) of C99, MATLAB and Python 3: an identifier written into
/// an export is none of them.
pub const KEYWORDS: &[&str] = &[
    // C99
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
    // MATLAB
    "classdef",
    "elseif",
    "end",
    "function",
    "global",
    "otherwise",
    "parfor",
    "persistent",
    "spmd",
    "try",
    "catch",
    // Python
    "False",
    "None",
    "True",
    "and",
    "as",
    "assert",
    "async",
    "await",
    "class",
    "def",
    "del",
    "except",
    "finally",
    "from",
    "import",
    "in",
    "is",
    "lambda",
    "nonlocal",
    "not",
    "or",
    "pass",
    "raise",
    "with",
    "yield",
];

/// Whether `s` is safe as an identifier in C, MATLAB and Python: an ASCII letter, then
/// letters, digits and `_`, at most 63 characters (MATLAB's `namelengthmax`), and no
/// keyword of the three.
pub fn is_safe(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|f| f.is_ascii_alphabetic())
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
        && s.len() <= 63
        && !KEYWORDS.contains(&s)
}

/// A name of the effect file as a part of identifiers: an effect's name with each `-`
/// written `_` (the only character an effect file allows beside letters, digits and
/// `_`), a parameter's (or a state's) name as it is. Anything else is refused, saying
/// why: `what` names it in the message (`effect`, `parameter`, `state`). At most `max` characters, so that the
/// identifiers built from it stay within 63.
pub fn ident(name: &str, what: &str, max: usize) -> std::result::Result<String, String> {
    let out = if what == "effect" {
        name.replace('-', "_")
    } else {
        name.to_string()
    };
    let first_ok = out
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
        && (what == "effect" || !out.starts_with(|c: char| c.is_ascii_digit()));
    if !first_ok || !out.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') || out.len() > max {
        return Err(format!(
            "the {what} name {name:?} cannot be written into C, MATLAB or Python code: it must be {} of at most {max} characters",
            if what == "effect" {
                "ASCII letters, digits, `-` and `_`"
            } else {
                "an ASCII letter or `_`, then letters, digits and `_`"
            }
        ));
    }
    Ok(out)
}

/// The code of `node` in `lang`: `var(name)` is the identifier of a variable of
/// [`VARIABLES`](crate::effect_file::formula::VARIABLES), `param(name)` that of one of
/// the effect's parameters or states (`None`: neither), else the name is a constant of
/// the language, written as its value.
pub fn emit(
    node: &Node,
    lang: Lang,
    var: &dyn Fn(&str) -> Option<String>,
    param: &dyn Fn(&str) -> Option<String>,
) -> Result<String> {
    let e = |n: &Node| emit(n, lang, var, param);
    Ok(match &node.kind {
        NodeKind::Num(x) => literal(*x, lang)?,
        NodeKind::Name(n) => match (var(n), param(n)) {
            (Some(v), _) | (None, Some(v)) => v,
            (None, None) => match crate::effect_file::formula::constant(n) {
                Some(x) => literal(x, lang)?,
                None => return Err(Error::Data(format!(
                    "the name {n:?} of a user effect's formula is neither a variable, a parameter nor a constant"
                ))),
            },
        },
        NodeKind::Neg(a) => format!("(-{})", e(a)?),
        NodeKind::Bin(op, a, b) => {
            let (a, b) = (e(a)?, e(b)?);
            match (op, lang) {
                ('+' | '-' | '*', Lang::C { .. } | Lang::Python) => format!("({a} {op} {b})"),
                ('/', Lang::C { .. }) => format!("({a} / {b})"),
                ('^', Lang::C { float }) => format!("{}({a}, {b})", c_fn("pow", float)),
                ('+' | '-', Lang::Matlab) => format!("({a} {op} {b})"),
                ('*' | '/', Lang::Matlab) => format!("({a} .{op} {b})"),
                ('^', Lang::Matlab) => format!("real_({a} .^ {b})"),
                ('/', Lang::Python) => format!("u.div({a}, {b})"),
                ('^', Lang::Python) => format!("u.pow({a}, {b})"),
                _ => {
                    return Err(Error::Data(format!(
                        "the operator {op:?} of a user effect's formula has no code"
                    )))
                }
            }
        }
        NodeKind::Call(f, args) => {
            let args = args.iter().map(e).collect::<Result<Vec<_>>>()?;
            call(f, &args, lang)?
        }
    })
}

/// A literal: the shortest digits that read back to the same double.
fn literal(x: f64, lang: Lang) -> Result<String> {
    let s = num(x)?;
    Ok(match lang {
        Lang::C { .. } => format!("L_({s})"),
        Lang::Matlab | Lang::Python => s,
    })
}

/// A C math function in the precision of the export (`sqrt` or `sqrtf`).
fn c_fn(name: &str, float: bool) -> String {
    if float {
        format!("{name}f")
    } else {
        name.to_string()
    }
}

/// The functions the user operations of the Python export (`_user_ops`) implement,
/// under the formula's names.
pub const PYTHON_FUNCTIONS: [&str; 29] = [
    "abs", "sqrt", "exp", "ln", "log", "log2", "log10", "tanh", "sinh", "cosh", "sin", "cos",
    "tan", "asin", "acos", "atan", "asinh", "acosh", "atanh", "floor", "ceil", "round", "trunc",
    "fract", "cbrt", "min", "max", "atan2", "sgn",
];

/// `f(args)` in `lang`, for every function a formula may call
/// ([`functions`](crate::effect_file::formula::functions)).
pub fn call(f: &str, args: &[String], lang: Lang) -> Result<String> {
    let one = |s: &str| -> String { s.replace('#', &args[0]) };
    let arity = if matches!(f, "min" | "max" | "atan2") {
        2
    } else {
        1
    };
    if args.len() != arity {
        return Err(Error::Data(format!(
            "`{f}` of a user effect's formula takes {arity} arguments, given {}",
            args.len()
        )));
    }
    let unknown = || {
        Error::Data(format!(
            "the function {f:?} of a user effect's formula has no code in the exports"
        ))
    };
    Ok(match lang {
        Lang::C { float } => match f {
            "sgn" | "signum" => format!("user_sgn({})", args[0]),
            "abs" => format!("{}({})", c_fn("fabs", float), args[0]),
            "ln" | "log" => format!("{}({})", c_fn("log", float), args[0]),
            "fract" => format!("({a} - {}({a}))", c_fn("trunc", float), a = args[0]),
            "min" | "max" => format!(
                "{}({}, {})",
                c_fn(&format!("f{f}"), float),
                args[0],
                args[1]
            ),
            "atan2" => format!("{}({}, {})", c_fn(f, float), args[0], args[1]),
            "sqrt" | "exp" | "log2" | "log10" | "tanh" | "sinh" | "cosh" | "sin" | "cos"
            | "tan" | "asin" | "acos" | "atan" | "asinh" | "acosh" | "atanh" | "floor" | "ceil"
            | "round" | "trunc" | "cbrt" => format!("{}({})", c_fn(f, float), args[0]),
            _ => return Err(unknown()),
        },
        Lang::Matlab => match f {
            "sgn" | "signum" => one("sign(#)"),
            "ln" | "log" => one("real_(log(#))"),
            "sqrt" | "log2" | "log10" | "asin" | "acos" | "acosh" | "atanh" => {
                format!("real_({f}({}))", args[0])
            }
            "trunc" => one("fix(#)"),
            "fract" => one("(# - fix(#))"),
            "cbrt" => one("nthroot(#, 3)"),
            "min" | "max" | "atan2" => format!("{f}({}, {})", args[0], args[1]),
            "abs" | "exp" | "tanh" | "sinh" | "cosh" | "sin" | "cos" | "tan" | "atan" | "asinh"
            | "floor" | "ceil" | "round" => format!("{f}({})", args[0]),
            _ => return Err(unknown()),
        },
        Lang::Python => match f {
            "sgn" | "signum" => one("_sgn(o, #, w)"),
            "min" | "max" | "atan2" => format!("u.{f}({}, {})", args[0], args[1]),
            _ if PYTHON_FUNCTIONS.contains(&f) => format!("u.{f}({})", args[0]),
            _ => return Err(unknown()),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect_file::formula::{functions, Formula};

    fn code(text: &str, lang: Lang) -> String {
        let p = vec!["k".to_string()];
        let f = Formula::compile(text, &p).unwrap();
        let var = |n: &str| (n == "v").then(|| "v_mm_s".to_string());
        let param = |n: &str| (n == "k").then(|| "U_e_k".to_string());
        emit(f.tree(), lang, &var, &param).unwrap()
    }

    #[test]
    fn every_function_a_formula_may_call_has_code_in_every_language() {
        for (f, n) in functions() {
            let args = vec!["x".to_string(); n];
            for lang in [
                Lang::C { float: false },
                Lang::C { float: true },
                Lang::Matlab,
                Lang::Python,
            ] {
                let c = call(&f, &args, lang).unwrap_or_else(|e| panic!("{f} {lang:?}: {e}"));
                assert!(c.contains('x'), "{f} {lang:?}: {c}");
            }
        }
    }

    #[test]
    fn code_is_fully_parenthesised_with_the_precedence_as_parsed() {
        assert_eq!(
            code("-v^2", Lang::C { float: false }),
            "(-pow(v_mm_s, L_(2e0)))"
        );
        assert_eq!(code("-v^2", Lang::Matlab), "(-real_(v_mm_s .^ 2e0))");
        assert_eq!(code("-v^2", Lang::Python), "(-u.pow(v_mm_s, 2e0))");
        assert_eq!(
            code("-(k + 0.5 * v) * sgn(v)", Lang::C { float: true }),
            "((-(U_e_k + (L_(5e-1) * v_mm_s))) * user_sgn(v_mm_s))"
        );
        assert_eq!(
            code("2 * PI / v", Lang::Matlab),
            "((2e0 .* 3.141592653589793e0) ./ v_mm_s)"
        );
        assert_eq!(code("min(v, k)", Lang::Python), "u.min(v_mm_s, U_e_k)");
    }

    #[test]
    fn identifiers_are_checked_or_refused() {
        assert_eq!(
            ident("pressure-friction", "effect", 32).unwrap(),
            "pressure_friction"
        );
        assert_eq!(ident("F0", "parameter", 24).unwrap(), "F0");
        for bad in ["a*/b", "x\ny", "a;b", "#include", "é", "", "!ls", "a\"b"] {
            assert!(ident(bad, "effect", 32).is_err(), "{bad:?}");
            assert!(ident(bad, "parameter", 24).is_err(), "{bad:?}");
        }
        assert!(ident("1x", "parameter", 24).is_err());
        assert!(ident(&"a".repeat(33), "effect", 32).is_err());
        assert!(is_safe("U_e_F0") && !is_safe("lambda") && !is_safe("_x") && !is_safe("end"));
    }
}
