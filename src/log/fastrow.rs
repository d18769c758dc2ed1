//! The common data row read in one pass over its bytes: every field a plain decimal
//! (`-?digits[.digits]`, quoted or bare, nothing around it), exactly as many fields as the
//! names row. Anything else (blanks, exponents, signs written `+`, text, trailing
//! delimiters, too many digits) is left to the general reader ([`super::table`]), which
//! then gives the same values or the error; this path only saves it the work.

/// How the fields of a row map to the columns read.
pub(crate) struct RowPlan {
    /// field delimiter
    pub delim: u8,
    /// decimal mark (`.` is always accepted too)
    pub decimal: u8,
    /// for each field of the row, the column it fills, or `usize::MAX` for none
    pub slot_of: Vec<usize>,
}

/// `10^i`, exact in an `f64` for every `i` here.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Read the row at the start of `b` (its line ends at the first `\n`, an `\r` before it
/// dropped) into `out` (`out[slot] = value` as [`RowPlan::slot_of`] says), and return where
/// the line ends: the index of its `\n`, or `b.len()`. None when the row is not of the
/// plain kind; `out` may then hold anything.
///
/// A number `m / 10^f` with `m < 2^53` and `f <= 22` is exact in both parts, and IEEE
/// division rounds the quotient correctly, so the value is bit for bit the one a
/// correctly rounded parser (Rust's, fast-float2's) gives for the same digits.
#[inline]
pub(crate) fn read_row(b: &[u8], plan: &RowPlan, out: &mut [f64]) -> Option<usize> {
    let mut i = 0;
    for (field, &slot) in plan.slot_of.iter().enumerate() {
        let quoted = b.get(i) == Some(&b'"');
        i += usize::from(quoted);
        let negative = b.get(i) == Some(&b'-');
        i += usize::from(negative);
        let (mut m, mut digits, mut frac, mut mark) = (0u64, 0u32, 0u32, false);
        while let Some(&c) = b.get(i) {
            if c.is_ascii_digit() {
                m = m.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
                digits += 1;
                frac += u32::from(mark);
            } else if !mark && (c == b'.' || (c == plan.decimal && (quoted || c != plan.delim))) {
                mark = true;
            } else {
                break;
            }
            i += 1;
        }
        // digits on both sides of a mark, few enough to be exact
        let bare_mark = mark && (frac == 0 || frac == digits);
        if digits == 0 || digits > 19 || bare_mark || m > 1 << 53 || frac > 22 {
            return None;
        }
        if quoted {
            if b.get(i) != Some(&b'"') {
                return None;
            }
            i += 1;
        }
        if slot != usize::MAX {
            let v = m as f64 / POW10[frac as usize];
            out[slot] = if negative { -v } else { v };
        }
        let last = field + 1 == plan.slot_of.len();
        match b.get(i) {
            Some(&c) if c == plan.delim && !last => i += 1,
            None if last => return Some(i),
            Some(b'\n') if last => return Some(i),
            Some(b'\r') if last && matches!(b.get(i + 1), None | Some(b'\n')) => {
                return Some(i + 1)
            }
            _ => return None,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::dialect::{parse_number, split_into};
    use proptest::prelude::*;

    /// The general reader's view of a line: its fields' numbers, or None.
    fn general(line: &str, delim: u8, decimal: u8, width: usize) -> Option<Vec<f64>> {
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.trim().is_empty() {
            return None;
        }
        let mut buf = Vec::new();
        split_into(line, delim, &mut buf);
        if buf.len() != width {
            return None;
        }
        buf.iter().map(|c| parse_number(c, decimal)).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 8192, ..ProptestConfig::default() })]
        /// Whatever this path reads, the general reader reads the same, bit for bit, and
        /// the line ends where it says.
        #[test]
        fn a_row_read_here_reads_the_same_there(
            cells in proptest::collection::vec("\"?-?[0-9]{0,12}[.,]?[0-9]{0,12}\"?|[0-9eE+. ,\"-]{0,6}", 1..5),
            semicolon in any::<bool>(),
            comma in any::<bool>(),
            end in "|\n|\r\n|\r|\rx|\n1,2",
        ) {
            let delim = if semicolon { b';' } else { b',' };
            let decimal = if comma { b',' } else { b'.' };
            let width = cells.len();
            let line = cells.join(if semicolon { ";" } else { "," });
            let text = format!("{line}{end}");
            let plan = RowPlan { delim, decimal, slot_of: (0..width).collect() };
            let mut out = vec![0.0; width];
            if let Some(stop) = read_row(text.as_bytes(), &plan, &mut out) {
                let want_stop = text.find('\n').unwrap_or(text.len());
                prop_assert_eq!(stop, want_stop, "{:?}", text);
                let want = general(&text[..stop], delim, decimal, width);
                prop_assert!(want.is_some(), "{:?} read here, not there", text);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&out), bits(&want.unwrap()), "{:?}", text);
            }
        }
    }

    #[test]
    fn plain_rows_are_read_and_others_left() {
        let plan = RowPlan {
            delim: b',',
            decimal: b'.',
            slot_of: vec![0, usize::MAX, 1],
        };
        let mut out = [0.0; 2];
        assert_eq!(
            read_row(b"\"0.5\",\"7\",\"-12.25\"\r\nx", &plan, &mut out),
            Some(19)
        );
        assert_eq!(out, [0.5, -12.25]);
        assert_eq!(read_row(b"1,2,3", &plan, &mut out), Some(5));
        assert_eq!(out, [1.0, 3.0]);
        for other in [
            &b"1,2,3,"[..],
            b"1,2",
            b"1,2,3,4",
            b"1, 2,3",
            b"1,2e3,3",
            b"1,+2,3",
            b"1.,2,3",
            b".5,2,3",
            b"1,2,\"3",
            b"1,2,3\rx",
            b"",
            b"12345678901234567890,1,2",
        ] {
            assert_eq!(read_row(other, &plan, &mut out), None, "{other:?}");
        }
    }
}
