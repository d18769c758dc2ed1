//! The upper median of a long stream of values, exactly, without storing the stream.
//!
//! The upper median of the finite values `S` of `v_0 .. v_(len-1)` is the element of rank
//! `floor(|S| / 2)` (0-based) of `S` in ascending [`f64::total_cmp`] order: the middle one
//! for an odd count, the upper of the two middle ones for an even count. Storing `S` and
//! selecting from it costs `8 |S|` bytes of fresh memory (on a million-row log, 2000 page
//! faults) and a selection over all of it. Here (Floyd and Rivest's idea, *Algorithm
//! 489*, CACM 1975) a sample of [`SAMPLE`] values, every `s`-th, brackets the median
//! between two of its values `lo <= hi`, a few standard deviations of the sample's rank
//! either side of its own median; one walk then counts `|S|`, the values below `lo`,
//! equal to `lo` and equal to `hi`, and keeps only those strictly between.
//!
//! If the rank `floor(|S| / 2)` falls among the values kept (or on `lo` or `hi`), the
//! answer is selected from them; if the sample misled the bracket (values periodic in the
//! sampling stride), they are stored and selected as before. Either way the result is
//! the same element.

/// Values sampled to place the bracket.
pub const SAMPLE: usize = 4096;

/// The upper median of the finite values among `value(0) .. value(len - 1)` (a value
/// left out is given as NaN), or None when there are none.
pub fn upper_median(len: usize, value: impl Fn(usize) -> f64) -> Option<f64> {
    let finite = || (0..len).map(&value).filter(|x| x.is_finite());
    if len <= 2 * SAMPLE {
        return select_upper(finite().collect());
    }
    let stride = len / SAMPLE;
    let mut sample: Vec<f64> = (0..len)
        .step_by(stride)
        .map(&value)
        .filter(|x| x.is_finite())
        .collect();
    if sample.is_empty() {
        // too few finite values for the sample to find any: no bracket to place
        return select_upper(finite().collect());
    }
    let s = sample.len();
    let margin = 3 * (s as f64).sqrt() as usize + 2;
    // the sample's order statistics at both ends of the bracket, by two selections
    // (the second among the values the first left at or below `hi`), not a sort
    let (i_lo, i_hi) = ((s / 2).saturating_sub(margin), (s / 2 + margin).min(s - 1));
    let hi = *sample.select_nth_unstable_by(i_hi, f64::total_cmp).1;
    let lo = *sample[..=i_hi]
        .select_nth_unstable_by(i_lo, f64::total_cmp)
        .1;
    let (mut n, mut below, mut at_lo, mut at_hi) = (0usize, 0usize, 0usize, 0usize);
    let mut between = Vec::with_capacity(4 * margin * stride);
    let (klo, khi) = (key(lo), key(hi));
    for x in finite() {
        // below or above, half and half and unpredictable: counted without a branch;
        // the few inside the bracket take one
        let kx = key(x);
        n += 1;
        below += usize::from(kx < klo);
        if kx >= klo && kx <= khi {
            if kx == klo {
                at_lo += 1;
            } else if kx == khi {
                at_hi += 1;
            } else {
                between.push(x);
            }
        }
    }
    let Some(r) = (n / 2).checked_sub(below) else {
        return select_upper(finite().collect());
    };
    if r < at_lo {
        return Some(lo);
    }
    let r = r - at_lo;
    if r < between.len() {
        return Some(*between.select_nth_unstable_by(r, f64::total_cmp).1);
    }
    if r - between.len() < at_hi {
        return Some(hi);
    }
    select_upper(finite().collect())
}

/// `x` as an integer in [`f64::total_cmp`]'s order (the same bit trick it uses).
#[inline]
fn key(x: f64) -> i64 {
    let b = x.to_bits() as i64;
    b ^ ((((b >> 63) as u64) >> 1) as i64)
}

/// The upper median of `v` by selection, None when it is empty.
fn select_upper(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The median as the readers took it before: store, drop the non-finite, select.
    fn stored(v: &[f64]) -> Option<f64> {
        select_upper(v.iter().copied().filter(|x| x.is_finite()).collect())
    }

    fn check(v: &[f64]) {
        let got = upper_median(v.len(), |i| v[i]);
        assert_eq!(
            got.map(f64::to_bits),
            stored(v).map(f64::to_bits),
            "n = {}",
            v.len()
        );
    }

    #[test]
    fn long_streams_give_the_stored_median() {
        let n = 100_003;
        // smooth, noisy, constant, two-valued, quantised, periodic in the stride, sorted
        // both ways, with non-finite values among them
        let noisy: Vec<f64> = (0..n).map(|i| ((i * 7919) % 10007) as f64 * 1e-3).collect();
        let stride = n / SAMPLE;
        check(&noisy);
        check(&vec![0.25; n]);
        check(
            &(0..n)
                .map(|i| if i % 3 == 0 { 1.0 } else { 2.0 })
                .collect::<Vec<_>>(),
        );
        check(
            &(0..n)
                .map(|i| ((i % 17) as f64).round())
                .collect::<Vec<_>>(),
        );
        check(
            &(0..n)
                .map(|i| if i % stride == 0 { 0.0 } else { i as f64 })
                .collect::<Vec<_>>(),
        );
        check(&(0..n).map(|i| i as f64).collect::<Vec<_>>());
        check(&(0..n).rev().map(|i| i as f64).collect::<Vec<_>>());
        let mut holes = noisy.clone();
        for i in (0..n).step_by(5) {
            holes[i] = if i % 2 == 0 { f64::NAN } else { f64::INFINITY };
        }
        check(&holes);
        check(&vec![f64::NAN; n]);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
        /// Whatever the values, the result is the stored median, bit for bit.
        #[test]
        fn any_stream_gives_the_stored_median(
            levels in proptest::collection::vec(-1e3f64..1e3, 1..40),
            picks in proptest::collection::vec(0usize..1000, 9000..20000),
            period in 1usize..50,
        ) {
            let v: Vec<f64> = picks
                .iter()
                .enumerate()
                .map(|(i, p)| levels[(p + i / period) % levels.len()])
                .collect();
            let got = upper_median(v.len(), |i| v[i]);
            prop_assert_eq!(got.map(f64::to_bits), stored(&v).map(f64::to_bits));
        }
    }
}
