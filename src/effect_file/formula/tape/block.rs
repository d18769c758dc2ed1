//! The tape's pass over many samples at once: [`Tape::eval_params_block`], the value and
//! the partials in the parameters at each sample by [`Tape::eval_into`]'s rules, the
//! ops read once per block of [`BLOCK`] samples instead of once per sample.

use super::{binary, binary_value, call, mul, pow_const, Op, Tape, DEPTH, LANES};

/// Samples per block of [`Tape::eval_params_block`].
pub const BLOCK: usize = 16;

impl Tape {
    /// [`Tape::eval_into`] at many samples in one pass, the partials in the parameters
    /// alone (lane `k` is parameter `k`, `param_lane` 0, no variable has a lane): the
    /// values into `value` (one per sample of `vars`) and the partials into `grad`
    /// (`params.len()` per sample, sample after sample). Each sample gets the arithmetic
    /// of [`Tape::eval_into`], to the bit; the tape's ops are read once per block of
    /// [`BLOCK`] samples instead of once per sample. False, with nothing written, where
    /// the tape has more parameters than [`LANES`].
    pub fn eval_params_block(
        &self,
        vars: &[[f64; 7]],
        params: &[f64],
        value: &mut [f64],
        grad: &mut [f64],
    ) -> bool {
        let k = params.len();
        let a = (vars, params, value, grad);
        match (k, self.peak <= 8) {
            (0..=4, true) => self.block::<4, 8>(a),
            (0..=4, false) => self.block::<4, DEPTH>(a),
            (5..=8, true) => self.block::<8, 8>(a),
            (5..=8, false) => self.block::<8, DEPTH>(a),
            (9..=LANES, true) => self.block::<LANES, 8>(a),
            (9..=LANES, false) => self.block::<LANES, DEPTH>(a),
            _ => return false,
        }
        true
    }

    /// [`Tape::eval_params_block`] on `N` lanes and a stack `D` deep, [`Tape::run`]'s
    /// rules sample by sample over each block.
    fn block<const N: usize, const D: usize>(
        &self,
        (vars, params, value, grad): (&[[f64; 7]], &[f64], &mut [f64], &mut [f64]),
    ) {
        let k = params.len();
        let mut val = [[0.0f64; BLOCK]; D];
        let mut live = [false; D];
        let mut g = [[[0.0f64; N]; BLOCK]; D];
        for (c, chunk) in vars.chunks(BLOCK).enumerate() {
            let m = chunk.len();
            let mut top = 0usize;
            for op in &self.ops {
                match *op {
                    Op::Num(x) => {
                        val[top] = [x; BLOCK];
                        live[top] = false;
                        top += 1;
                    }
                    Op::Var(i) => {
                        for (v, x) in val[top].iter_mut().zip(chunk) {
                            *v = x[i];
                        }
                        live[top] = false;
                        top += 1;
                    }
                    Op::Param(p) => {
                        val[top] = [params.get(p).copied().unwrap_or(f64::NAN); BLOCK];
                        live[top] = p < N;
                        if p < N {
                            let mut unit = [0.0; N];
                            unit[p] = 1.0;
                            g[top] = [unit; BLOCK];
                        }
                        top += 1;
                    }
                    Op::Neg => {
                        let a = top - 1;
                        for s in 0..m {
                            val[a][s] = -val[a][s];
                            if live[a] {
                                g[a][s].iter_mut().for_each(|d| *d = -*d);
                            }
                        }
                    }
                    Op::PowConst(cst, n, n1) => {
                        let a = top - 1;
                        for s in 0..m {
                            let x = val[a][s];
                            val[a][s] = pow_const(x, cst, n);
                            if live[a] {
                                let d = cst * pow_const(x, cst - 1.0, n1);
                                g[a][s].iter_mut().for_each(|p| *p = mul(d, *p));
                            }
                        }
                    }
                    Op::Call(f) => {
                        let a = top - 1;
                        for s in 0..m {
                            let (v, d) = call(f, val[a][s]);
                            val[a][s] = v;
                            if live[a] {
                                g[a][s]
                                    .iter_mut()
                                    .for_each(|g| *g = if *g == 0.0 { 0.0 } else { *g * d });
                            }
                        }
                    }
                    Op::Bin(_) | Op::Min | Op::Max => {
                        top -= 1;
                        let (a, b) = (top - 1, top);
                        let (vlo, vhi) = val.split_at_mut(b);
                        let (va, vb) = (&mut vlo[a], &vhi[0]);
                        if live[a] || live[b] {
                            if !live[a] {
                                g[a] = [[0.0; N]; BLOCK];
                            }
                            live[a] = true;
                            let (lo, hi) = g.split_at_mut(b);
                            for s in 0..m {
                                let q = if live[b] { hi[0][s] } else { [0.0; N] };
                                va[s] = binary(*op, va[s], vb[s], &mut lo[a][s], &q);
                            }
                        } else {
                            for s in 0..m {
                                va[s] = binary_value(*op, va[s], vb[s]);
                            }
                        }
                    }
                }
            }
            let at = c * BLOCK;
            value[at..at + m].copy_from_slice(&val[0][..m]);
            for s in 0..m {
                let out = &mut grad[(at + s) * k..(at + s + 1) * k];
                for (l, o) in out.iter_mut().enumerate() {
                    *o = if live[0] { g[0][s][l] } else { 0.0 };
                }
            }
        }
    }
}
