//! The formula language of effect files and of `synth --force-term`/`--pressure-term`,
//! read as written mathematics (MATLAB, Python and Julia) reads it, then handed to
//! `exmex` fully parenthesised, so that exmex's own precedence never decides:
//!
//! ```text
//! sum     := product (("+" | "-") product)*      left-associative
//! product := unary (("*" | "/") unary)*          left-associative
//! unary   := ("-" | "+") unary | power           -x^2 = -(x^2)
//! power   := atom ("^" unary)?                   2^3^2 = 2^(3^2), 2^-1 = 0.5
//! atom    := number | name | name "(" sum ("," sum)* ")" | "(" sum ")"
//! number  := digits ["." digits] [("e" | "E") ["+" | "-"] digits] | "." digits [...]
//! ```
//!
//! Numbers take scientific notation (`1e-9`, `2.5E3`, `.5`); a name is a letter or `_`
//! followed by letters, digits and `_` (or any text in braces, `{name}`).

/// One node of a parsed formula, with the byte range of the text it was read from.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// what it is
    pub kind: NodeKind,
    /// byte offset of its first character in the formula
    pub start: usize,
    /// byte offset one past its last character
    pub end: usize,
}

/// What a [`Node`] is.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeKind {
    /// a literal, never negative (a sign is [`NodeKind::Neg`])
    Num(f64),
    /// a variable, parameter or constant, resolved by the caller
    Name(String),
    /// `-a`
    Neg(Box<Node>),
    /// `a op b`, `op` one of `+ - * / ^`
    Bin(char, Box<Node>, Box<Node>),
    /// `f(a)` or `f(a, b)`
    Call(String, Vec<Node>),
}

/// Why a formula does not parse: the byte offset of the offending token and what is
/// wrong, in words that name the token and its 1-based character position.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntaxError {
    /// byte offset of the offending token
    pub offset: usize,
    /// what is wrong and what to do
    pub message: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Sym(char),
    End,
}

/// The 1-based character position of byte `offset` in `text`.
pub fn column(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].chars().count() + 1
}

struct Parser<'a> {
    text: &'a str,
    toks: Vec<(Tok, usize, usize)>,
    at: usize,
    /// the functions: name and number of arguments
    functions: &'a [(String, usize)],
}

/// Split `text` into tokens with their byte ranges.
fn tokens(text: &str) -> Result<Vec<(Tok, usize, usize)>, SyntaxError> {
    let b = text.as_bytes();
    let mut out = vec![];
    let mut i = 0;
    let err = |offset: usize, message: String| SyntaxError { offset, message };
    while i < text.len() {
        let c = text[i..].chars().next().expect("a char at a boundary");
        let start = i;
        if c.is_whitespace() {
            i += c.len_utf8();
        } else if c.is_ascii_digit() || (c == '.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let digits = |mut j: usize| {
                while b.get(j).is_some_and(u8::is_ascii_digit) {
                    j += 1;
                }
                j
            };
            i = digits(i);
            if b.get(i) == Some(&b'.') {
                i = digits(i + 1);
            }
            if matches!(b.get(i), Some(b'e' | b'E')) {
                let sign = usize::from(matches!(b.get(i + 1), Some(b'+' | b'-')));
                if !b.get(i + 1 + sign).is_some_and(u8::is_ascii_digit) {
                    return Err(err(start, format!(
                        "the number `{}` at character {} has an exponent without digits; write it as 1e-3 or 2.5E3",
                        &text[start..(i + 1 + sign).min(text.len())],
                        column(text, start)
                    )));
                }
                i = digits(i + 1 + sign);
            }
            let next = text[i..].chars().next();
            if next.is_some_and(|n| n.is_alphanumeric() || n == '_' || n == '.') {
                let end = text[i..]
                    .find(|n: char| !(n.is_alphanumeric() || n == '_' || n == '.'))
                    .map_or(text.len(), |k| i + k);
                return Err(err(start, format!(
                    "`{}` at character {} is not a number (a number such as 2, 0.5, .5 or 1e-9, then an operator: write 2*x, not 2x)",
                    &text[start..end],
                    column(text, start)
                )));
            }
            let value: f64 = text[start..i].parse().expect("digits parse as f64");
            if !value.is_finite() {
                return Err(err(
                    start,
                    format!(
                        "the number `{}` at character {} is too large for a double",
                        &text[start..i],
                        column(text, start)
                    ),
                ));
            }
            out.push((Tok::Num(value), start, i));
        } else if c.is_alphabetic() || c == '_' {
            let end = text[i..]
                .find(|n: char| !(n.is_alphanumeric() || n == '_'))
                .map_or(text.len(), |k| i + k);
            out.push((Tok::Name(text[i..end].to_string()), start, end));
            i = end;
        } else if c == '{' {
            let Some(k) = text[i..].find('}') else {
                return Err(err(
                    start,
                    format!(
                        "the `{{` at character {} is never closed by a `}}`",
                        column(text, start)
                    ),
                ));
            };
            out.push((Tok::Name(text[i + 1..i + k].to_string()), start, i + k + 1));
            i += k + 1;
        } else if "+-*/^(),".contains(c) {
            out.push((Tok::Sym(c), start, i + 1));
            i += 1;
        } else {
            return Err(err(start, format!(
                "`{c}` at character {} is not part of a formula (numbers, names, + - * / ^, parentheses and commas)",
                column(text, start)
            )));
        }
    }
    out.push((Tok::End, text.len(), text.len()));
    Ok(out)
}

impl Parser<'_> {
    fn peek(&self) -> &Tok {
        &self.toks[self.at].0
    }

    fn here(&self) -> (usize, usize) {
        (self.toks[self.at].1, self.toks[self.at].2)
    }

    fn bump(&mut self) -> (Tok, usize, usize) {
        let t = self.toks[self.at].clone();
        self.at = (self.at + 1).min(self.toks.len() - 1);
        t
    }

    /// The current token as a message names it: `` `x` at character 7 ``.
    fn shown(&self) -> String {
        let (s, e) = self.here();
        match self.peek() {
            Tok::End => "the end of the formula".to_string(),
            _ => format!(
                "`{}` at character {}",
                &self.text[s..e],
                column(self.text, s)
            ),
        }
    }

    fn error(&self, message: String) -> SyntaxError {
        SyntaxError {
            offset: self.here().0.min(self.text.len()),
            message,
        }
    }

    fn sum(&mut self) -> Result<Node, SyntaxError> {
        let mut left = self.product()?;
        while let Tok::Sym(op @ ('+' | '-')) = *self.peek() {
            self.bump();
            let right = self.product()?;
            left = bin(op, left, right);
        }
        Ok(left)
    }

    fn product(&mut self) -> Result<Node, SyntaxError> {
        let mut left = self.unary()?;
        while let Tok::Sym(op @ ('*' | '/')) = *self.peek() {
            self.bump();
            let right = self.unary()?;
            left = bin(op, left, right);
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Node, SyntaxError> {
        match *self.peek() {
            Tok::Sym(sign @ ('-' | '+')) => {
                let (start, _) = self.here();
                self.bump();
                let a = self.unary()?;
                if sign == '+' {
                    return Ok(a);
                }
                let end = a.end;
                Ok(Node {
                    kind: NodeKind::Neg(Box::new(a)),
                    start,
                    end,
                })
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Node, SyntaxError> {
        let base = self.atom()?;
        if *self.peek() == Tok::Sym('^') {
            self.bump();
            let exponent = self.unary()?;
            return Ok(bin('^', base, exponent));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Node, SyntaxError> {
        let (start, end) = self.here();
        match self.peek().clone() {
            Tok::Num(x) => {
                self.bump();
                Ok(Node {
                    kind: NodeKind::Num(x),
                    start,
                    end,
                })
            }
            Tok::Name(name) => {
                self.bump();
                let arity = self.functions.iter().find(|(f, _)| *f == name).map(|f| f.1);
                match (arity, self.peek()) {
                    (Some(n), Tok::Sym('(')) => self.call(name, n, start),
                    (None, Tok::Sym('(')) => Err(SyntaxError {
                        offset: start,
                        message: format!(
                            "unknown function `{name}` at character {}; the functions are {}",
                            column(self.text, start),
                            self.functions
                                .iter()
                                .map(|f| f.0.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    }),
                    (Some(_), _) => Err(SyntaxError {
                        offset: start,
                        message: format!(
                            "`{name}` at character {} is a function: call it as {name}(x)",
                            column(self.text, start)
                        ),
                    }),
                    (None, _) => Ok(Node {
                        kind: NodeKind::Name(name),
                        start,
                        end,
                    }),
                }
            }
            Tok::Sym('(') => {
                self.bump();
                let inner = self.sum()?;
                self.close(start)?;
                Ok(Node {
                    kind: inner.kind,
                    start,
                    end: self.toks[self.at - 1].2,
                })
            }
            Tok::Sym(')') if self.unmatched_close() => Err(self.error(format!(
                "the `)` at character {} closes no `(`",
                column(self.text, start)
            ))),
            _ => Err(self.error(format!(
                "expected a number, a name or `(`, found {}",
                self.shown()
            ))),
        }
    }

    /// Whether the current `)` has no `(` before it.
    fn unmatched_close(&self) -> bool {
        let depth = self.toks[..self.at].iter().fold(0i64, |d, t| match t.0 {
            Tok::Sym('(') => d + 1,
            Tok::Sym(')') => d - 1,
            _ => d,
        });
        depth <= 0
    }

    /// Expect the `)` of the `(` at byte `open`.
    fn close(&mut self, open: usize) -> Result<(), SyntaxError> {
        match self.peek() {
            Tok::Sym(')') => {
                self.bump();
                Ok(())
            }
            Tok::End => Err(SyntaxError {
                offset: open,
                message: format!(
                    "the `(` at character {} is never closed; add a `)`",
                    column(self.text, open)
                ),
            }),
            _ => Err(self.error(format!(
                "expected an operator or `)` to close the `(` at character {}, found {}",
                column(self.text, open),
                self.shown()
            ))),
        }
    }

    /// `name(a, ...)` with `n` arguments, the name at byte `start`, at the `(`.
    fn call(&mut self, name: String, n: usize, start: usize) -> Result<Node, SyntaxError> {
        let (open, _) = self.here();
        self.bump();
        let mut args = vec![self.sum()?];
        while *self.peek() == Tok::Sym(',') {
            self.bump();
            args.push(self.sum()?);
        }
        self.close(open)?;
        if args.len() != n {
            return Err(SyntaxError {
                offset: start,
                message: format!(
                    "`{name}` at character {} takes {n} argument{}, given {}",
                    column(self.text, start),
                    if n == 1 { "" } else { "s" },
                    args.len()
                ),
            });
        }
        Ok(Node {
            kind: NodeKind::Call(name, args),
            start,
            end: self.toks[self.at - 1].2,
        })
    }
}

fn bin(op: char, a: Node, b: Node) -> Node {
    let (start, end) = (a.start, b.end);
    Node {
        kind: NodeKind::Bin(op, Box::new(a), Box::new(b)),
        start,
        end,
    }
}

/// Parse `text`; `functions` are the names that may be called, with their number of
/// arguments.
pub fn parse(text: &str, functions: &[(String, usize)]) -> Result<Node, SyntaxError> {
    let mut p = Parser {
        text,
        toks: tokens(text)?,
        at: 0,
        functions,
    };
    if *p.peek() == Tok::End {
        return Err(p.error("the formula is empty".into()));
    }
    let node = p.sum()?;
    match p.peek() {
        Tok::End => Ok(node),
        Tok::Sym(')') => Err(p.error(format!(
            "the `)` at character {} closes no `(`",
            column(text, p.here().0)
        ))),
        _ => Err(p.error(format!(
            "{} follows a complete expression; an operator (+ - * / ^) or a comma is missing before it",
            p.shown()
        ))),
    }
}

impl Node {
    /// The text it was read from.
    pub fn text<'t>(&self, formula: &'t str) -> &'t str {
        &formula[self.start..self.end]
    }

    /// The names it uses, each with the byte offset of its first use, in order of use.
    pub fn names(&self) -> Vec<(String, usize)> {
        let mut out: Vec<(String, usize)> = vec![];
        self.visit(&mut |n| {
            if let NodeKind::Name(s) = &n.kind {
                if !out.iter().any(|(o, _)| o == s) {
                    out.push((s.clone(), n.start));
                }
            }
        });
        out
    }

    fn visit(&self, f: &mut impl FnMut(&Node)) {
        f(self);
        match &self.kind {
            NodeKind::Neg(a) => a.visit(f),
            NodeKind::Bin(_, a, b) => {
                a.visit(f);
                b.visit(f);
            }
            NodeKind::Call(_, args) => args.iter().for_each(|a| a.visit(f)),
            NodeKind::Num(_) | NodeKind::Name(_) => {}
        }
    }

    /// The fully parenthesised text exmex parses to the same tree: every node in
    /// parentheses, names in braces, `min(a, b)` as exmex's binary `(a)min(b)`, numbers
    /// in decimal (Rust prints the shortest digits that read back to the same double);
    /// `constant(name)` gives the value of a name that is a constant, else it stays a name.
    pub fn exmex(&self, constant: &impl Fn(&str) -> Option<f64>) -> String {
        match &self.kind {
            NodeKind::Num(x) => format!("({x})"),
            NodeKind::Name(n) => match constant(n) {
                Some(x) => format!("({x})"),
                None => format!("({{{n}}})"),
            },
            NodeKind::Neg(a) => format!("(-{})", a.exmex(constant)),
            NodeKind::Bin(op, a, b) => {
                format!("({}{op}{})", a.exmex(constant), b.exmex(constant))
            }
            NodeKind::Call(f, args) => match args.as_slice() {
                [a, b] => format!("({}{f}{})", a.exmex(constant), b.exmex(constant)),
                _ => format!(
                    "({f}({}))",
                    args.iter().map(|a| a.exmex(constant)).collect::<String>()
                ),
            },
        }
    }

    /// The node's direct sub-expressions.
    pub fn children(&self) -> Vec<&Node> {
        match &self.kind {
            NodeKind::Neg(a) => vec![a],
            NodeKind::Bin(_, a, b) => vec![a, b],
            NodeKind::Call(_, args) => args.iter().collect(),
            NodeKind::Num(_) | NodeKind::Name(_) => vec![],
        }
    }
}
