//! The file line of every data row, without a number per row. Rows follow one another
//! line by line except where blank lines lie between them, so the lines are kept as runs:
//! the first row of each run and its line, `line(i) = line_b + (i - row_b)` for the last
//! run `b` that starts at or before row `i`. A log without blank lines is one run; on a
//! million-row log that is 8 MB of memory the reader neither faults in nor fills.

/// The 1-based file line of each data row of a log.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RowLines {
    /// `(first row, its line)` of every run, rows increasing
    runs: Vec<(usize, usize)>,
    len: usize,
}

impl RowLines {
    /// No rows yet.
    pub fn new() -> RowLines {
        RowLines::default()
    }

    /// Append a row on `line` (after the line of the last row appended).
    pub fn push(&mut self, line: usize) {
        self.run_from(self.len, line);
        self.len += 1;
    }

    /// Append `other`'s rows after these.
    pub fn extend(&mut self, other: &RowLines) {
        for &(r, l) in &other.runs {
            self.run_from(self.len + r, l);
        }
        self.len += other.len;
    }

    /// Row `row` (the next) on `line`: a new run unless it continues the last one.
    fn run_from(&mut self, row: usize, line: usize) {
        if self.runs.last().is_none_or(|&(r, l)| l + (row - r) != line) {
            self.runs.push((row, line));
        }
    }

    /// How many rows.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The line of row `i`, None past the last row.
    pub fn get(&self, i: usize) -> Option<usize> {
        if i >= self.len {
            return None;
        }
        let b = self.runs.partition_point(|&(r, _)| r <= i) - 1;
        let (r, l) = self.runs[b];
        Some(l + (i - r))
    }

    /// Every row's line, in order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.runs.iter().enumerate().flat_map(move |(b, &(r, l))| {
            let end = self.runs.get(b + 1).map_or(self.len, |n| n.0);
            (0..end - r).map(move |k| l + k)
        })
    }
}

impl FromIterator<usize> for RowLines {
    fn from_iter<I: IntoIterator<Item = usize>>(lines: I) -> RowLines {
        let mut out = RowLines::new();
        lines.into_iter().for_each(|l| out.push(l));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever the gaps, the runs give back every line pushed, pieces joined or not.
        #[test]
        fn runs_give_back_the_lines(gaps in proptest::collection::vec(1usize..4, 0..200), cut in 0usize..200) {
            let mut lines = vec![];
            let mut at = 5;
            for g in gaps {
                lines.push(at);
                at += g;
            }
            let whole: RowLines = lines.iter().copied().collect();
            prop_assert_eq!(whole.iter().collect::<Vec<_>>(), lines.clone());
            prop_assert_eq!(whole.len(), lines.len());
            for (i, l) in lines.iter().enumerate() {
                prop_assert_eq!(whole.get(i), Some(*l));
            }
            prop_assert_eq!(whole.get(lines.len()), None);
            let cut = cut.min(lines.len());
            let mut joined: RowLines = lines[..cut].iter().copied().collect();
            joined.extend(&lines[cut..].iter().copied().collect());
            prop_assert_eq!(joined, whole);
        }
    }

    #[test]
    fn a_log_without_blank_lines_is_one_run() {
        let lines: RowLines = (7..1007).collect();
        assert_eq!(lines.runs.len(), 1);
        assert_eq!(lines.get(999), Some(1006));
    }
}
