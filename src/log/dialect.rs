//! The file's dialect: field delimiter, decimal mark, and the quote-aware field splitter
//! and number parser every other part of the reader uses.

/// Split one line into fields, quote-aware, without allocating: `out` is cleared and
/// refilled with slices of `line`. Surrounding quotes and blanks are removed; a doubled
/// quote inside a quoted field is left as written (no number contains one).
pub(crate) fn split_into<'a>(line: &'a str, delim: u8, out: &mut Vec<&'a str>) {
    out.clear();
    let b = line.as_bytes();
    let mut i = 0;
    loop {
        while i < b.len() && (b[i] == b' ' || (b[i] == b'\t' && delim != b'\t')) {
            i += 1;
        }
        if i < b.len() && b[i] == b'"' {
            let start = i + 1;
            let mut j = start;
            let mut end = b.len();
            while j < b.len() {
                if b[j] == b'"' {
                    if j + 1 < b.len() && b[j + 1] == b'"' {
                        j += 2;
                        continue;
                    }
                    end = j;
                    break;
                }
                j += 1;
            }
            out.push(line.get(start..end).unwrap_or(""));
            // skip whatever follows the closing quote up to the delimiter
            let mut k = end;
            while k < b.len() && b[k] != delim {
                k += 1;
            }
            if k >= b.len() {
                return;
            }
            i = k + 1;
        } else {
            let start = i;
            let mut k = i;
            while k < b.len() && b[k] != delim {
                k += 1;
            }
            out.push(line.get(start..k).unwrap_or("").trim());
            if k >= b.len() {
                return;
            }
            i = k + 1;
        }
    }
}

/// How many delimiters a line has outside quotes.
fn count_delims(line: &str, delim: u8) -> usize {
    let mut n = 0;
    let mut quoted = false;
    for &c in line.as_bytes() {
        if c == b'"' {
            quoted = !quoted;
        } else if c == delim && !quoted {
            n += 1;
        }
    }
    n
}

/// Parse a cell as a number with the given decimal mark (`.` always accepted too).
/// Only finite numbers count: `inf`, `NaN` and friends are not numbers here.
///
/// The digits go to `fast-float2` (Eisel-Lemire, correctly rounded, as Rust's own
/// parser); the whole cell must be the number, and a non-finite result (`inf`, `nan`,
/// `1e999`) is refused, which leaves exactly what Rust's parser takes from cells made of
/// digits, signs, marks and exponents.
pub(crate) fn parse_number(cell: &str, decimal: u8) -> Option<f64> {
    let s = cell.as_bytes();
    if s.is_empty() || s.len() > 64 {
        return None;
    }
    let v = if decimal == b',' && s.contains(&b',') {
        let mut buf = [0u8; 64];
        for (d, &c) in buf.iter_mut().zip(s) {
            *d = if c == b',' { b'.' } else { c };
        }
        whole_number(&buf[..s.len()])?
    } else {
        whole_number(s)?
    };
    v.is_finite().then_some(v)
}

/// `s` read as one floating-point number, or None when anything is left over.
fn whole_number(s: &[u8]) -> Option<f64> {
    match fast_float2::parse_partial::<f64, _>(s) {
        Ok((v, n)) if n == s.len() => Some(v),
        _ => None,
    }
}

/// Guess the delimiter from sample lines (the data, usually the file's last lines):
/// the candidate that splits the most lines into the same number of fields (at least two),
/// preferring tab, then `;` (whose files use `,` as decimal mark), then `,`.
pub(crate) fn sniff_delimiter(sample: &[&str]) -> u8 {
    let mut best = (b',', 0.0f64);
    for delim in [b'\t', b';', b','] {
        let counts: Vec<usize> = sample.iter().map(|l| count_delims(l, delim)).collect();
        let mut sorted = counts.clone();
        sorted.sort_unstable();
        // the most frequent count
        let (mut mode, mut mode_n, mut run_v, mut run_n) = (0usize, 0usize, usize::MAX, 0usize);
        for &c in &sorted {
            if c == run_v {
                run_n += 1;
            } else {
                run_v = c;
                run_n = 1;
            }
            if run_n > mode_n {
                mode = run_v;
                mode_n = run_n;
            }
        }
        if mode == 0 || counts.is_empty() {
            continue;
        }
        let frac = mode_n as f64 / counts.len() as f64;
        if frac > best.1 + 1e-9 {
            best = (delim, frac);
        }
    }
    best.0
}

/// Guess the decimal mark from data lines split by `delim`: `,` when more number cells use
/// a comma than a point (with `,` as delimiter only quoted cells can hold one).
pub(crate) fn sniff_decimal(sample: &[&str], delim: u8) -> u8 {
    let (mut commas, mut points) = (0usize, 0usize);
    let mut fields = Vec::new();
    for line in sample {
        split_into(line, delim, &mut fields);
        for f in &fields {
            if f.contains(',') && !f.contains('.') && parse_number(f, b',').is_some() {
                commas += 1;
            } else if f.contains('.') && parse_number(f, b'.').is_some() {
                points += 1;
            }
        }
    }
    if commas > points {
        b','
    } else {
        b'.'
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The parser before fast-float2 (a character check, then Rust's own), the oracle.
    fn std_number(cell: &str, decimal: u8) -> Option<f64> {
        let s = cell.as_bytes();
        if s.is_empty() || s.len() > 64 {
            return None;
        }
        let allowed =
            |c: u8| c.is_ascii_digit() || b"+-.eE".contains(&c) || (c == b',' && decimal == b',');
        if !s.iter().all(|&c| allowed(c)) || !s.iter().any(u8::is_ascii_digit) {
            return None;
        }
        let v: f64 = cell.replace(',', ".").parse().ok()?;
        v.is_finite().then_some(v)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4096, ..ProptestConfig::default() })]
        /// Every cell reads as Rust's own parser read it, bit for bit.
        #[test]
        fn numbers_read_as_rusts_parser_reads_them(
            cell in "[0-9+\\-.eE,]{1,14}|[0-9a-zA-Z+\\-., _]{1,9}|-?[0-9]{1,20}\\.[0-9]{0,20}([eE][+-]?[0-9]{1,3})?",
            comma in any::<bool>(),
        ) {
            let d = if comma { b',' } else { b'.' };
            prop_assert_eq!(
                parse_number(&cell, d).map(f64::to_bits),
                std_number(&cell, d).map(f64::to_bits),
                "{:?}", cell
            );
        }
    }

    #[test]
    fn splits_quoted_and_bare_fields() {
        let mut f = Vec::new();
        split_into(r#""0,5";"1";x ; "a""b";"#, b';', &mut f);
        assert_eq!(f, vec!["0,5", "1", "x", "a\"\"b", ""]);
        split_into("", b',', &mut f);
        assert_eq!(f, vec![""]);
        split_into("\"unterminated", b',', &mut f);
        assert_eq!(f, vec!["unterminated"]);
    }

    #[test]
    fn numbers_with_either_mark() {
        assert_eq!(parse_number("0,5", b','), Some(0.5));
        assert_eq!(parse_number("-1.5E-3", b'.'), Some(-1.5e-3));
        assert_eq!(parse_number("0,5", b'.'), None);
        assert_eq!(parse_number("inf", b'.'), None);
        assert_eq!(parse_number("NaN", b'.'), None);
        assert_eq!(parse_number("-", b'.'), None);
    }

    #[test]
    fn sniffs_semicolon_with_decimal_comma() {
        let s = ["0;0,1366;0,005", "0,02;0,1372;0,005", "0,04;0,1463;0,0051"];
        let d = sniff_delimiter(&s);
        assert_eq!(d, b';');
        assert_eq!(sniff_decimal(&s, d), b',');
        let q = ["\"0,5\",\"1,25\"", "\"1,5\",\"2\""];
        assert_eq!(sniff_delimiter(&q), b',');
        assert_eq!(sniff_decimal(&q, b','), b',');
        let t = ["1\t2.5\t3", "2\t2.5\t3"];
        assert_eq!(sniff_delimiter(&t), b'\t');
    }
}
