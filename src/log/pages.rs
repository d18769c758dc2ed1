//! Large buffers backed by huge pages where the kernel offers them. A fresh buffer of
//! `b` bytes is faulted in on first write one 4 KiB page at a time: on a million-row log,
//! its four columns (32 MB) cost about 8 000 faults, a fifth of the reader's time. Advised `MADV_HUGEPAGE` (Linux, transparent huge pages in `madvise` mode), the
//! same memory comes in 2 MiB pages, 512 times fewer faults. The advice changes how the
//! kernel backs the pages, never their contents: elsewhere, or where the kernel declines,
//! the buffer is the same plain zeroed `Vec`.

/// Buffers smaller than this are not advised: a huge page must fit inside the buffer's
/// mapping, so a buffer of a few MiB gains little.
const ADVISE_MIN_BYTES: usize = 4 << 20;

/// `n` zeros, backed by huge pages where the kernel offers them.
pub(crate) fn zeroed(n: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    advise_huge(&mut v);
    v
}

#[cfg(target_os = "linux")]
fn advise_huge(v: &mut [f64]) {
    const PAGE: usize = 4096;
    let bytes = std::mem::size_of_val(v);
    if bytes < ADVISE_MIN_BYTES {
        return;
    }
    let start = v.as_mut_ptr() as usize;
    let first = start.next_multiple_of(PAGE);
    let len = (start + bytes - first) / PAGE * PAGE;
    // SAFETY: the range lies inside `v`'s allocation, which is live and ours alone here.
    // MADV_HUGEPAGE is advice on how to back it: it changes no byte of it and frees
    // nothing, and its result (refused where huge pages are off) changes nothing either.
    unsafe {
        libc::madvise(first as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge(_: &mut [f64]) {}

#[cfg(test)]
mod tests {
    #[test]
    fn buffers_are_zeroed_whatever_their_size() {
        for n in [0, 1, 1000, (super::ADVISE_MIN_BYTES / 8) + 3] {
            let v = super::zeroed(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|x| *x == 0.0));
        }
    }
}
