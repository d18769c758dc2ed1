//! Rows added to the normal equations a block at a time. [`NormalEquations::add_row`]
//! updates `A += J_i^T J_i` one row at a time, a short loop per parameter; a block of
//! [`BLOCK`] rows stored by column turns each update into dot products over contiguous
//! memory, `A_ab += sum_i J_ia J_ib`, `g_a += sum_i J_ia r_i`, which the compiler
//! vectorises. The sums are the same; only their order differs (by rounding).

use super::NormalEquations;

/// Rows per block.
pub const BLOCK: usize = 16;

/// Rows waiting to be added to a set of normal equations.
#[derive(Debug, Clone)]
pub struct RowBlock {
    k: usize,
    n: usize,
    /// the rows' Jacobian entries by column: `cols[a][i] = J_ia`
    cols: Vec<[f64; BLOCK]>,
    r: [f64; BLOCK],
}

impl RowBlock {
    /// An empty block for rows of `k` entries.
    pub fn new(k: usize) -> RowBlock {
        RowBlock {
            k,
            n: 0,
            cols: vec![[0.0; BLOCK]; k],
            r: [0.0; BLOCK],
        }
    }

    /// Add residual `r` with its Jacobian row `row` (length k); a full block goes into
    /// `ne` (its upper triangle, as [`NormalEquations::add_row`] writes it).
    pub fn push(&mut self, ne: &mut NormalEquations, r: f64, row: &[f64]) {
        assert_eq!(row.len(), self.k, "a Jacobian row of the wrong length");
        for (c, &v) in self.cols.iter_mut().zip(row) {
            c[self.n] = v;
        }
        self.r[self.n] = r;
        self.n += 1;
        if self.n == BLOCK {
            self.flush(ne);
        }
    }

    /// Add the rows still waiting to `ne`.
    pub fn flush(&mut self, ne: &mut NormalEquations) {
        if self.n == 0 {
            return;
        }
        // rows not filled count as zero
        for c in &mut self.cols {
            c[self.n..].fill(0.0);
        }
        self.r[self.n..].fill(0.0);
        let k = self.k;
        for (a, ca) in self.cols.iter().enumerate() {
            ne.jtr[a] += dot(ca, &self.r);
            let dst = &mut ne.jtj[a * k + a..(a + 1) * k];
            for (d, cb) in dst.iter_mut().zip(&self.cols[a..]) {
                *d += dot(ca, cb);
            }
        }
        ne.rtr += dot(&self.r, &self.r);
        ne.m += self.n;
        self.n = 0;
    }
}

/// `sum_i a_i b_i` in four interleaved partial sums (so that it vectorises).
#[inline]
fn dot(a: &[f64; BLOCK], b: &[f64; BLOCK]) -> f64 {
    let mut s = [0.0; 4];
    for (x, y) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for j in 0..4 {
            s[j] += x[j] * y[j];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_sum_to_what_rows_sum_to() {
        let k = 5;
        // 37 rows: two full blocks and a partial one, some entries zero
        let rows: Vec<(f64, Vec<f64>)> = (0..37)
            .map(|i| {
                let f = i as f64;
                let row = (0..k)
                    .map(|a| {
                        if (i + a) % 4 == 0 {
                            0.0
                        } else {
                            (f * 0.37 + a as f64).sin()
                        }
                    })
                    .collect();
                ((f * 1.3).cos(), row)
            })
            .collect();
        let mut by_row = NormalEquations::new(k);
        let mut by_block = NormalEquations::new(k);
        let mut block = RowBlock::new(k);
        for (r, row) in &rows {
            by_row.add_row(*r, row);
            block.push(&mut by_block, *r, row);
        }
        block.flush(&mut by_block);
        assert_eq!(by_block.m, 37);
        for (a, b) in by_row
            .jtj
            .iter()
            .zip(&by_block.jtj)
            .chain(by_row.jtr.iter().zip(&by_block.jtr))
        {
            assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}");
        }
        assert!((by_row.rtr - by_block.rtr).abs() <= 1e-12 * by_row.rtr);
    }
}
