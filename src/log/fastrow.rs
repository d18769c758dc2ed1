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
pub(crate) const POW10: [f64; 23] = [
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
        let is_mark = |c: u8| c == b'.' || (c == plan.decimal && (quoted || c != plan.delim));
        let (mut m, mut digits, mut frac, mut mark) = (0u64, 0u32, 0u32, false);
        if let Some(short) = short_number(b, i, is_mark) {
            (m, digits, frac, mark, i) = short;
        } else {
            while let Some(&c) = b.get(i) {
                if c.is_ascii_digit() {
                    m = m.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
                    digits += 1;
                    frac += u32::from(mark);
                } else if !mark && is_mark(c) {
                    mark = true;
                } else {
                    break;
                }
                i += 1;
            }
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

/// `10^i` for the fraction digits [`short_number`] (up to 7) and
/// [`super::rowmask`] (up to 8) read.
pub(crate) const POW10_U64: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// The number at `b[i..]` when both its parts are short, read 8 bytes at a time (SWAR):
/// at most 7 digits, then a decimal mark (`is_mark`) and at most 7 more. Gives the
/// digits' value, their count, the fraction's count, whether it had a mark and where it
/// ends, exactly as the byte-at-a-time loop of [`read_row`] would; None (that loop reads
/// it) for a longer part or fewer than 8 bytes left.
#[inline]
fn short_number(
    b: &[u8],
    i: usize,
    is_mark: impl Fn(u8) -> bool,
) -> Option<(u64, u32, u32, bool, usize)> {
    let (n1, v1) = digits8(b, i)?;
    let j = i + n1 as usize;
    if n1 == 8 {
        return None;
    }
    if !is_mark(b[j]) {
        return Some((v1, n1, 0, false, j));
    }
    let (n2, v2) = digits8(b, j + 1)?;
    if n2 == 8 {
        return None;
    }
    let m = v1 * POW10_U64[n2 as usize] + v2;
    Some((m, n1 + n2, n2, true, j + 1 + n2 as usize))
}

/// How many of the 8 bytes at `b[i..]` are ASCII digits before the first that is not
/// (8 when all are), and their value; None when fewer than 8 bytes are left. Each byte
/// is tested without a carry into its neighbours: `t = byte ^ 0x30` is a digit's value
/// exactly when its high nibble is 0 and its low nibble at most 9 (`+ 6` carries out of
/// the nibble otherwise). The digits, moved to the top of the word with zeros below, are
/// summed in three multiplications (the 8-digit step of fast_float, Lemire 2021).
#[inline]
fn digits8(b: &[u8], i: usize) -> Option<(u32, u64)> {
    let bytes: [u8; 8] = b.get(i..i + 8)?.try_into().ok()?;
    let t = u64::from_le_bytes(bytes) ^ 0x3030_3030_3030_3030;
    let high = t & 0xF0F0_F0F0_F0F0_F0F0;
    let low = ((t & 0x0F0F_0F0F_0F0F_0F0F) + 0x0606_0606_0606_0606) & 0x1010_1010_1010_1010;
    let n = (high | low).trailing_zeros() / 8;
    if n == 0 {
        return Some((0, 0));
    }
    // the n digits last of 8, zeros (leading) before them
    Some((n, digits_value(t << (8 * (8 - n)))))
}

/// The value of 8 digits given as their values a byte each (`byte - b'0'`), the most
/// significant in the lowest byte (as they are read from text, little-endian); leading
/// zeros for fewer. Pairs, then fours, then all eight are summed in three
/// multiplications.
#[inline(always)]
pub(crate) fn digits_value(v: u64) -> u64 {
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    const MASK: u64 = 0x0000_00FF_0000_00FF;
    const MUL1: u64 = 0x000F_4240_0000_0064;
    const MUL2: u64 = 0x0000_2710_0000_0001;
    ((v & MASK).wrapping_mul(MUL1)).wrapping_add(((v >> 16) & MASK).wrapping_mul(MUL2)) >> 32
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
    fn eight_bytes_give_their_leading_digits() {
        let cases: [(&[u8], u32, u64); 6] = [
            (b"12345678", 8, 12_345_678),
            (b"0042.5,x", 4, 42),
            (b"7\",1,2,3", 1, 7),
            (b".1234567", 0, 0),
            (b"9876543:", 7, 9_876_543),
            (b"00000001", 8, 1),
        ];
        for (b, n, v) in cases {
            assert_eq!(digits8(b, 0), Some((n, v)), "{:?}", std::str::from_utf8(b));
        }
        assert_eq!(digits8(b"1234567", 0), None);
        // every byte that is not a digit stops the count, whatever its bits
        for c in (0..=255u8).filter(|c| !c.is_ascii_digit()) {
            let mut b = *b"11111111";
            b[3] = c;
            assert_eq!(digits8(&b, 0), Some((3, 111)), "byte {c}");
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
