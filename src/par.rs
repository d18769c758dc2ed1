//! Independent pieces of work spread over the cores: the files of a data set read, the
//! logs of a fit segmented, the data files hashed, each on a thread of its own.

/// `f` of every item, in the items' order: one thread per item, at most as many at once
/// as the machine has cores (in waves of that many). One item, or one core: on the
/// calling thread. Each result is kept, so an error is reported as the first item's.
pub fn map<'a, T: Sync, R: Send>(items: &'a [T], f: impl Fn(&'a T) -> R + Sync) -> Vec<R> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if items.len() <= 1 || cores <= 1 {
        return items.iter().map(f).collect();
    }
    let f = &f;
    let mut out = Vec::with_capacity(items.len());
    for wave in items.chunks(cores) {
        std::thread::scope(|sc| {
            let handles: Vec<_> = wave.iter().map(|x| sc.spawn(move || f(x))).collect();
            out.extend(
                handles
                    .into_iter()
                    .map(|h| h.join().expect("worker thread")),
            );
        });
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn results_come_in_the_items_order() {
        let items: Vec<usize> = (0..23).collect();
        let out = super::map(&items, |i| {
            // the later items finish first
            std::thread::sleep(std::time::Duration::from_micros(50 * (23 - *i) as u64));
            i * i
        });
        assert_eq!(out, items.iter().map(|i| i * i).collect::<Vec<_>>());
        assert!(super::map(&[] as &[usize], |i| *i).is_empty());
    }
}
