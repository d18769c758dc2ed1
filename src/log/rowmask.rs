//! The common data row of [`super::fastrow`] read from bit masks of its first 64 bytes.
//!
//! [`super::fastrow::read_row`] walks a row field after field: where a field starts is
//! known only once the one before it is read, so the reads of a row's numbers cannot
//! overlap. Here one look at the row's first [`WIDE`] bytes marks where its delimiters,
//! quotes, signs, decimal marks and digits are (a bit per byte, 16 bytes per SSE2
//! compare), the fields' bounds come from the delimiter mask alone, and each field's
//! digits are read from where the masks place them, independently of the others.
//!
//! A row is read here only when the masks show every field to be the plain kind
//! (`"?-?D+(.D+)?"?` with at most 8 digits on each side of the mark and a mantissa of at
//! most `2^53`), and its line ends within the bytes looked at; any other row is left to
//! `read_row`. A value is `m / 10^f`, the same division of the same exact parts as
//! `read_row`'s, so the same bits.

use super::fastrow::{digits_value, RowPlan, POW10, POW10_U64};

/// Bytes of a row looked at: a row whose line ends further on is left to `read_row`.
const WIDE: usize = 64;

/// Bytes that must follow a row's start for it to be read here: the row, and room for
/// an 8-byte load of a field's digits that starts on its last byte.
const NEEDED: usize = WIDE + 8;

/// Most digits on either side of the mark read here (one 8-byte load each).
const PART_MAX: usize = 8;

/// Bit `k` set where byte `k` of the 64 is of each kind.
#[derive(Debug, Default, PartialEq)]
struct Masks {
    delim: u64,
    newline: u64,
    quote: u64,
    minus: u64,
    mark: u64,
    digit: u64,
}

/// Whether rows of `plan` can be read here: a delimiter that is none of the characters a
/// plain field is made of, and a decimal mark that is not the delimiter (a comma decimal
/// with comma delimiters counts as a mark only inside quotes: `read_row`'s to tell).
pub(crate) fn suits(plan: &RowPlan) -> bool {
    let d = plan.delim;
    d != plan.decimal && !d.is_ascii_digit() && !b"\"-.\r\n".contains(&d)
}

/// [`super::fastrow::read_row`] of the row at the start of `b`, for a `plan` that
/// [`suits`]: the same values and line end, or None (left to it) when the row is not
/// plain, or its line is longer than [`WIDE`] bytes, or fewer than [`NEEDED`] bytes are
/// left.
#[inline]
pub(crate) fn read_row_masked(b: &[u8], plan: &RowPlan, out: &mut [f64]) -> Option<usize> {
    let w: &[u8; NEEDED] = b.get(..NEEDED)?.try_into().ok()?;
    let m = masks(w, plan.delim, plan.decimal);
    if m.newline == 0 {
        return None;
    }
    let end = m.newline.trailing_zeros() as usize;
    let stop = if end > 0 && w[end - 1] == b'\r' {
        end - 1
    } else {
        end
    };
    let content = (1u64 << stop) - 1;
    // nothing but digits, delimiters, quotes, minus signs and marks before the line end
    if !(m.digit | m.delim | m.quote | m.minus | m.mark) & content != 0 {
        return None;
    }
    let mut delims = m.delim & content;
    if delims.count_ones() as usize + 1 != plan.slot_of.len() {
        return None;
    }
    let mut s = 0;
    for &slot in &plan.slot_of {
        let t = if delims == 0 {
            stop
        } else {
            delims.trailing_zeros() as usize
        };
        delims &= delims.wrapping_sub(1);
        let field = bits(s, t);
        // quoted whole, or not at all
        let quotes = m.quote & field;
        let (a, z) = if quotes == 0 {
            (s, t)
        } else if t >= s + 2 && quotes == (1 << s | 1 << (t - 1)) {
            (s + 1, t - 1)
        } else {
            return None;
        };
        // a minus sign first, or none
        let minus = m.minus & field;
        let negative = minus != 0;
        if negative && minus != 1 << a {
            return None;
        }
        let a = a + usize::from(negative);
        // at most one mark, with digits on both sides of it; digits everywhere else
        let marks = m.mark & field;
        let (int_end, frac_start) = if marks == 0 {
            (z, z)
        } else {
            if marks & (marks - 1) != 0 {
                return None;
            }
            let p = marks.trailing_zeros() as usize;
            (p, p + 1)
        };
        let (ni, nf) = (int_end.checked_sub(a)?, z.checked_sub(frac_start)?);
        if ni == 0 || ni > PART_MAX || nf > PART_MAX || (marks != 0 && nf == 0) {
            return None;
        }
        let mant = digits_at(w, a, ni) * POW10_U64[nf] + digits_at(w, frac_start, nf);
        if mant > 1 << 53 {
            return None;
        }
        if slot != usize::MAX {
            let v = mant as f64 / POW10[nf];
            out[slot] = if negative { -v } else { v };
        }
        s = t + 1;
    }
    Some(end)
}

/// Bits `s .. t` (`s <= t <= 64`, `s < 64`).
#[inline(always)]
fn bits(s: usize, t: usize) -> u64 {
    let below_t = if t >= 64 { u64::MAX } else { (1u64 << t) - 1 };
    below_t & !((1u64 << s) - 1)
}

/// The value of the `n <= 8` ASCII digits at `w[i..i + n]` (`i + 8 <= w.len()`).
#[inline(always)]
fn digits_at(w: &[u8; NEEDED], i: usize, n: usize) -> u64 {
    if n == 0 {
        return 0;
    }
    let bytes: [u8; 8] = w[i..i + 8].try_into().expect("8 bytes");
    let t = u64::from_le_bytes(bytes) ^ 0x3030_3030_3030_3030;
    digits_value(t << (8 * (8 - n)))
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn masks(w: &[u8; NEEDED], delim: u8, decimal: u8) -> Masks {
    use std::arch::x86_64::*;
    let mut m = Masks::default();
    // SAFETY: SSE2 is part of every x86_64 CPU (the target's baseline), so its
    // instructions run wherever this code does; each load reads bytes 16k .. 16k + 16 of
    // `w`, which holds NEEDED >= WIDE bytes, and needs no alignment.
    unsafe {
        let splat = |c: u8| _mm_set1_epi8(c as i8);
        let (d, nl, q, mi, dot, dec) = (
            splat(delim),
            splat(b'\n'),
            splat(b'"'),
            splat(b'-'),
            splat(b'.'),
            splat(decimal),
        );
        let (below0, above9) = (splat(b'0' - 1), splat(b'9' + 1));
        for k in 0..WIDE / 16 {
            let v = _mm_loadu_si128(w.as_ptr().add(16 * k).cast());
            let mask = |x: __m128i| u64::from(_mm_movemask_epi8(x) as u16) << (16 * k);
            m.delim |= mask(_mm_cmpeq_epi8(v, d));
            m.newline |= mask(_mm_cmpeq_epi8(v, nl));
            m.quote |= mask(_mm_cmpeq_epi8(v, q));
            m.minus |= mask(_mm_cmpeq_epi8(v, mi));
            m.mark |= mask(_mm_or_si128(_mm_cmpeq_epi8(v, dot), _mm_cmpeq_epi8(v, dec)));
            // signed compares: bytes of 0x80 and above are negative, below '0'
            m.digit |= mask(_mm_and_si128(
                _mm_cmpgt_epi8(v, below0),
                _mm_cmplt_epi8(v, above9),
            ));
        }
    }
    m
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn masks(w: &[u8; NEEDED], delim: u8, decimal: u8) -> Masks {
    masks_bytewise(w, delim, decimal)
}

/// [`masks`] a byte at a time: elsewhere than x86_64, and the SSE2 version's reference
/// in the tests.
#[cfg(any(test, not(target_arch = "x86_64")))]
#[inline(always)]
fn masks_bytewise(w: &[u8; NEEDED], delim: u8, decimal: u8) -> Masks {
    let mut m = Masks::default();
    for (k, &c) in w[..WIDE].iter().enumerate() {
        m.delim |= u64::from(c == delim) << k;
        m.newline |= u64::from(c == b'\n') << k;
        m.quote |= u64::from(c == b'"') << k;
        m.minus |= u64::from(c == b'-') << k;
        m.mark |= u64::from(c == b'.' || c == decimal) << k;
        m.digit |= u64::from(c.is_ascii_digit()) << k;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::fastrow::read_row;
    use proptest::prelude::*;

    fn plan(delim: u8, decimal: u8, width: usize) -> RowPlan {
        // every third field skipped, as a column not read
        let slot_of = (0..width)
            .map(|f| if f % 3 == 2 { usize::MAX } else { f })
            .collect();
        RowPlan {
            delim,
            decimal,
            slot_of,
        }
    }

    /// `text` with a long line after it, so that the masks have their 72 bytes.
    fn padded(text: &str) -> Vec<u8> {
        format!("{text}\n{}", "7".repeat(NEEDED)).into_bytes()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 8192, ..ProptestConfig::default() })]
        /// Whatever is read here, `read_row` reads the same, bit for bit, with the same
        /// line end (and `read_row` is the general reader's equal, fastrow's test).
        #[test]
        fn a_row_read_here_reads_the_same_field_by_field(
            cells in proptest::collection::vec("\"?-?[0-9]{0,10}[.,]?[0-9]{0,10}\"?|[0-9eE+. ,\"\r-]{0,5}", 1..6),
            semicolon in any::<bool>(),
            comma in any::<bool>(),
            end in "|\n|\r\n|\r|\rx|\r\r\n",
        ) {
            let (delim, decimal) = (if semicolon { b';' } else { b',' }, if comma { b',' } else { b'.' });
            let plan = plan(delim, decimal, cells.len());
            let line = cells.join(if semicolon { ";" } else { "," });
            let b = padded(&format!("{line}{end}"));
            let (mut here, mut there) = (vec![f64::NAN; cells.len()], vec![f64::NAN; cells.len()]);
            if suits(&plan) {
                if let Some(stop) = read_row_masked(&b, &plan, &mut here) {
                    let want = read_row(&b, &plan, &mut there);
                    prop_assert_eq!(Some(stop), want, "{:?}", line);
                    for (f, &slot) in plan.slot_of.iter().enumerate() {
                        if slot != usize::MAX {
                            prop_assert_eq!(here[slot].to_bits(), there[slot].to_bits(), "field {} of {:?}", f, line);
                        }
                    }
                }
            }
        }

        /// A plain row that fits is read here (not left to `read_row`), as it reads.
        #[test]
        fn plain_rows_are_read_here(
            cells in proptest::collection::vec(("-?", 1u32..=8, 0u32..=8, any::<u64>(), any::<bool>()), 1..5),
            crlf in any::<bool>(),
        ) {
            let text: Vec<String> = cells.iter().map(|(sign, ni, nf, bits, quoted)| {
                let int = format!("{:0w$}", bits % 10u64.pow(*ni), w = *ni as usize);
                let frac = format!("{:0w$}", (bits >> 32) % 10u64.pow(*nf), w = *nf as usize);
                let number = if *nf == 0 { format!("{sign}{int}") } else { format!("{sign}{int}.{frac}") };
                if *quoted { format!("\"{number}\"") } else { number }
            }).collect();
            let line = text.join(",");
            prop_assume!(line.len() + 2 <= WIDE);
            // digits of a mantissa of at most 2^53 (15 of them always are)
            prop_assume!(cells.iter().all(|(_, ni, nf, bits, _)| {
                (bits % 10u64.pow(*ni)) * 10u64.pow(*nf) + (bits >> 32) % 10u64.pow(*nf) <= 1 << 53
            }));
            let b = padded(&format!("{line}{}", if crlf { "\r" } else { "" }));
            let plan = plan(b',', b'.', cells.len());
            let (mut here, mut there) = (vec![f64::NAN; cells.len()], vec![f64::NAN; cells.len()]);
            let stop = read_row_masked(&b, &plan, &mut here);
            prop_assert!(stop.is_some(), "{:?} left to read_row", line);
            prop_assert_eq!(stop, read_row(&b, &plan, &mut there));
            for &slot in plan.slot_of.iter().filter(|&&s| s != usize::MAX) {
                prop_assert_eq!(here[slot].to_bits(), there[slot].to_bits(), "{:?}", line);
            }
        }
    }

    proptest! {
        /// The SSE2 masks are the byte-at-a-time ones, whatever the bytes (signed
        /// compares and all).
        #[test]
        fn masks_of_any_bytes_are_those_taken_a_byte_at_a_time(
            bytes in proptest::collection::vec(any::<u8>(), NEEDED),
            delim in any::<u8>(),
            decimal in any::<u8>(),
        ) {
            let w: &[u8; NEEDED] = bytes.as_slice().try_into().unwrap();
            prop_assert_eq!(masks(w, delim, decimal), masks_bytewise(w, delim, decimal));
        }
    }

    #[test]
    fn rows_it_leaves_to_read_row() {
        let plan = plan(b',', b'.', 3);
        let mut out = [0.0; 3];
        assert_eq!(
            read_row_masked(&padded("\"0.5\",\"7\",\"-12.25\""), &plan, &mut out),
            Some(18)
        );
        assert_eq!([out[0], out[1]], [0.5, 7.0]);
        for other in [
            "1,2,3,",
            "1,2",
            "1, 2,3",
            "1,2e3,3",
            "1,+2,3",
            "1.,2,3",
            ".5,2,3",
            "1,2,\"3",
            "1,2-,3",
            "1,2.5.1,3",
            "123456789,1,2",
            "1.123456789,1,2",
            "90071993.54740993,1,2",
            "1,2,3\rx",
            "1\r,2,3",
        ] {
            assert_eq!(
                read_row_masked(&padded(other), &plan, &mut out),
                None,
                "{other:?}"
            );
        }
        // a line longer than the bytes looked at, or too few bytes left
        let long = format!("1,2,{}", "3".repeat(WIDE));
        assert_eq!(read_row_masked(&padded(&long), &plan, &mut out), None);
        assert_eq!(read_row_masked(b"1,2,3\n", &plan, &mut out), None);
        // a comma decimal mark with comma delimiters is read_row's to tell
        assert!(!suits(&RowPlan {
            delim: b',',
            decimal: b',',
            slot_of: vec![0]
        }));
        assert!(suits(&RowPlan {
            delim: b';',
            decimal: b',',
            slot_of: vec![0]
        }));
    }
}
