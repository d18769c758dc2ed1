//! The first-order states of user effects (issue 25, item 5), integrated along a log one
//! sample step at a time, with their sensitivities where a fit streams its rows
//! (`fit::user_states` gives a fit's user terms this view).
//!
//! A state `s` of an effect declares `ds/dt = r(x, u, s)` and `s(t_0) = start(x_0, u)`.
//! At each sample the rate is written as affine in its own state, `r = a + b s` (`b =
//! dr/ds` from the formula's partials, `a = r - b s`), and over the step from `t_0` to
//! `t_1 = t_0 + h` the coefficient `a` is taken as linear between the two samples, `b` as
//! their mean. That is integrated exactly:
//!
//! ```text
//! s_1 = e s_0 + a_0 h f1(x) + (a_1 - a_0) h f2(x),   x = b h,   e = exp(x),
//! f1(x) = (e - 1) / x,   f2(x) = (e - 1 - x) / x^2
//! ```
//!
//! so a rate linear in its state with a constant `b` (a lag, `(P_t - p_m) / tau`) is
//! integrated exactly over each step on an input linear between samples, as the catalogue's
//! `sensor-lag` is ([`crate::model::lag`], the same equation for `b = -1/tau`). A rate
//! that is not linear in its state is linearised at the step's start. Other states of
//! the effect enter a rate at their values at the step's start.
//!
//! The sensitivities follow from the same step: `ds_1/dθ = e ds_0/dθ + h f1 da_0/dθ +
//! h f2 (da_1/dθ - da_0/dθ) + (h e s_0 + h^2 f1'(x) a_0 + h^2 f2'(x) (a_1 - a_0)) db/dθ`,
//! with `da/dθ`, `db/dθ` from the rate's partials (`db/dθ` by a difference of the partials
//! across a step of the state, exact for a rate linear in it).

use super::formula::Vars;
use super::UserEffect;

/// `(f1, f2, f1', f2')` at `x` (module docs), by their series near 0.
fn phis(x: f64) -> (f64, f64, f64, f64) {
    if x.abs() < 1e-2 {
        let x2 = x * x;
        let x3 = x2 * x;
        (
            1.0 + x / 2.0 + x2 / 6.0 + x3 / 24.0,
            0.5 + x / 6.0 + x2 / 24.0 + x3 / 120.0,
            0.5 + x / 3.0 + x2 / 8.0 + x3 / 30.0,
            1.0 / 6.0 + x / 12.0 + x2 / 40.0 + x3 / 180.0,
        )
    } else {
        let em1 = x.exp_m1();
        let e = em1 + 1.0;
        (
            em1 / x,
            (em1 - x) / (x * x),
            (x * e - em1) / (x * x),
            (x * em1 - 2.0 * (em1 - x)) / (x * x * x),
        )
    }
}

/// A rate's affine coefficients at one sample, with their rows.
#[derive(Debug, Clone, Default)]
struct Coef {
    t: f64,
    a: f64,
    b: f64,
    row_a: Vec<f64>,
    row_b: Vec<f64>,
}

/// Buffers reused from sample to sample.
#[derive(Debug, Clone, Default)]
struct Scratch {
    own: Vec<f64>,
    du: Vec<f64>,
    part: Vec<f64>,
    /// a formula's partials in `own`
    g: Vec<f64>,
}

/// The states of a fit's user effects along one log: their values at the current sample
/// and, over `lanes` entries, their rows of derivatives (none with `lanes = 0`).
#[derive(Debug, Clone)]
pub struct StateWalk {
    /// per state: its effect and its place among that effect's states
    of: Vec<(usize, usize)>,
    values: Vec<f64>,
    rows: Vec<Vec<f64>>,
    /// per state, the rate's coefficients at the last sample, and at this one
    prev: Vec<Coef>,
    next: Vec<Coef>,
    started: bool,
    lanes: usize,
    scratch: std::cell::RefCell<Scratch>,
}

/// How a formula's explicit partials map onto a row: `(dv, du, row)`, `dv` its partials
/// in the modelled variables, `du` in the fit's user parameters (all of them, 0 for other
/// effects'), `row` (zeroed) to fill.
pub type Explicit<'a> = dyn FnMut(&Vars, &[f64], &mut [f64]) + 'a;

/// The variables a model moves: `P_c`, `P_t` and `A`.
pub const MODELLED: [bool; 7] = [false, false, true, true, false, false, true];
const NONE: [bool; 7] = [false; 7];

impl StateWalk {
    /// The states of `terms`, not yet started, with rows of `lanes` entries.
    pub fn new(terms: &Layout<'_>, lanes: usize) -> StateWalk {
        let of: Vec<(usize, usize)> = (terms.effects().iter().enumerate())
            .flat_map(|(e, x)| (0..x.states.len()).map(move |j| (e, j)))
            .collect();
        let n = of.len();
        let coef = Coef {
            row_a: vec![0.0; lanes],
            row_b: vec![0.0; lanes],
            ..Coef::default()
        };
        StateWalk {
            of,
            values: vec![0.0; n],
            rows: vec![vec![0.0; lanes]; n],
            prev: vec![coef.clone(); n],
            next: vec![coef; n],
            started: false,
            lanes,
            scratch: std::cell::RefCell::new(Scratch {
                du: vec![0.0; terms.n()],
                part: vec![0.0; lanes],
                ..Scratch::default()
            }),
        }
    }

    /// Whether there is no state.
    pub fn is_empty(&self) -> bool {
        self.of.is_empty()
    }

    /// The states of effect `e`, in its order, at the current sample.
    pub fn of_effect(&self, e: usize) -> impl Iterator<Item = (f64, &[f64])> + '_ {
        (self.of.iter().zip(&self.values).zip(&self.rows))
            .filter(move |((o, _), _)| o.0 == e)
            .map(|((_, v), r)| (*v, r.as_slice()))
    }

    /// Effect `e`'s argument slice, `[u_e..., s_e...]`, with state `j` moved by `ds`, into `own`.
    fn own(
        &self,
        terms: &Layout<'_>,
        (e, u): (usize, &[f64]),
        moved: Option<(usize, f64)>,
        own: &mut Vec<f64>,
    ) {
        let (at, k) = (terms.offset(e), terms.effects()[e].params.len());
        own.clear();
        own.extend_from_slice(&u[at..at + k]);
        own.extend(self.of_effect(e).map(|(v, _)| v));
        if let Some((j, ds)) = moved {
            own[k + j] += ds;
        }
    }

    /// A formula's row at the current states: its explicit partials through `explicit`,
    /// and through the effect's states but `skip`, their rows; `du` a buffer of the fit's
    /// user parameters' length.
    #[allow(clippy::too_many_arguments)]
    fn row_of(
        &self,
        terms: &Layout<'_>,
        e: usize,
        (dv, g): (&Vars, &[f64]),
        skip: Option<usize>,
        explicit: &mut Explicit<'_>,
        du: &mut [f64],
        row: &mut [f64],
    ) {
        let (at, k) = (terms.offset(e), terms.effects()[e].params.len());
        du.fill(0.0);
        du[at..at + k].copy_from_slice(&g[..k]);
        row.fill(0.0);
        explicit(dv, du, row);
        for (j, (_, srow)) in self.of_effect(e).enumerate() {
            if Some(j) != skip && g[k + j] != 0.0 {
                row.iter_mut()
                    .zip(srow)
                    .for_each(|(r, s)| *r += g[k + j] * s);
            }
        }
    }

    /// State `q`'s rate coefficients at time `t` and variables `vars`, at the current
    /// states, into `c`.
    fn coef(
        &self,
        terms: &Layout<'_>,
        q: usize,
        (t, vars, u): (f64, &Vars, &[f64]),
        explicit: &mut Explicit<'_>,
        c: &mut Coef,
    ) {
        let (e, j) = self.of[q];
        let k = terms.effects()[e].params.len();
        let rate = &terms.effects()[e].states[j].rate;
        let s = self.values[q];
        let want = if self.lanes > 0 { &MODELLED } else { &NONE };
        let mut sc = self.scratch.borrow_mut();
        let Scratch { own, du, g, .. } = &mut *sc;
        self.own(terms, (e, u), None, own);
        let mut dv = [0.0; 7];
        g.resize(own.len(), 0.0);
        let r = rate.value_partials_into(vars, own, want, &mut dv, g);
        let b = g[k + j];
        if self.lanes > 0 {
            self.row_of(terms, e, (&dv, g), Some(j), explicit, du, &mut c.row_a);
            let ds = 1e-3 * s.abs().max(1.0);
            self.own(terms, (e, u), Some((j, ds)), own);
            rate.value_partials_into(vars, own, want, &mut dv, g);
            self.row_of(terms, e, (&dv, g), Some(j), explicit, du, &mut c.row_b);
            for (rb, ra) in c.row_b.iter_mut().zip(&c.row_a) {
                *rb = (*rb - ra) / ds;
            }
            // a = r - b s at this s: its row holds s fixed
            (c.row_a.iter_mut().zip(&c.row_b)).for_each(|(ra, rb)| *ra -= rb * s);
        }
        (c.t, c.a, c.b) = (t, r - b * s, b);
    }

    /// Step every state to the sample at time `t` with variables `vars` (the first call
    /// starts them from their `start` formulas); `u` the fit's user parameters.
    pub fn advance(
        &mut self,
        terms: &Layout<'_>,
        (t, vars, u): (f64, &Vars, &[f64]),
        explicit: &mut Explicit<'_>,
    ) {
        let n = self.of.len();
        if n == 0 {
            return;
        }
        let mut next = std::mem::take(&mut self.next);
        if !self.started {
            self.started = true;
            for q in 0..n {
                let (e, j) = self.of[q];
                let fx = &terms.effects()[e];
                let k = fx.params.len();
                let at = terms.offset(e);
                let want = if self.lanes > 0 { &MODELLED } else { &NONE };
                let (s0, dv, g) = fx.states[j]
                    .start
                    .value_partials(vars, &u[at..at + k], want);
                self.values[q] = s0;
                if self.lanes > 0 {
                    let mut du = vec![0.0; terms.n()];
                    du[at..at + k].copy_from_slice(&g[..k]);
                    self.rows[q].fill(0.0);
                    explicit(&dv, &du, &mut self.rows[q]);
                }
            }
            for (q, c) in next.iter_mut().enumerate() {
                self.coef(terms, q, (t, vars, u), explicit, c);
            }
            std::mem::swap(&mut self.prev, &mut next);
            self.next = next;
            return;
        }
        for (q, c) in next.iter_mut().enumerate() {
            self.coef(terms, q, (t, vars, u), explicit, c);
        }
        for (q, c1) in next.iter().enumerate() {
            let c0 = &self.prev[q];
            let h = c1.t - c0.t;
            if h > 0.0 {
                let b = 0.5 * (c0.b + c1.b);
                let x = b * h;
                let e = x.exp();
                let (f1, f2, d1, d2) = phis(x);
                let s0 = self.values[q];
                let da = c1.a - c0.a;
                self.values[q] = e * s0 + c0.a * h * f1 + da * h * f2;
                if self.lanes > 0 {
                    let gb = h * e * s0 + h * h * (d1 * c0.a + d2 * da);
                    let row = &mut self.rows[q];
                    for (l, r) in row.iter_mut().enumerate() {
                        *r = e * *r
                            + h * f1 * c0.row_a[l]
                            + h * f2 * (c1.row_a[l] - c0.row_a[l])
                            + gb * 0.5 * (c0.row_b[l] + c1.row_b[l]);
                    }
                }
            }
        }
        std::mem::swap(&mut self.prev, &mut next);
        self.next = next;
    }
}

/// The user effects a [`StateWalk`] steps the states of: the effects, where each one's
/// parameters start in the fit's vector of user parameters `u`, and that vector's length.
#[derive(Debug, Clone, Copy)]
pub struct Layout<'a> {
    /// the effects, in the fit's order
    pub effects: &'a [UserEffect],
    /// where each effect's parameters start in `u`
    pub at: &'a [usize],
    /// the length of `u`
    pub n: usize,
}

impl Layout<'_> {
    /// The effects.
    pub fn effects(&self) -> &[UserEffect] {
        self.effects
    }
    /// Where effect `e`'s parameters start in `u`.
    pub fn offset(&self, e: usize) -> usize {
        self.at[e]
    }
    /// The length of `u`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The summed force term (N) at one sample, the states at `walk`'s.
    pub fn force_in(&self, vars: &Vars, u: &[f64], walk: &StateWalk) -> f64 {
        self.sum_in(vars, u, walk, false)
    }

    /// The summed tank-pressure term (kPa) at one sample, the states at `walk`'s.
    pub fn pressure_in(&self, vars: &Vars, u: &[f64], walk: &StateWalk) -> f64 {
        self.sum_in(vars, u, walk, true)
    }

    fn sum_in(&self, vars: &Vars, u: &[f64], walk: &StateWalk, pressure: bool) -> f64 {
        let mut total = 0.0;
        for (e, fx) in self.effects().iter().enumerate() {
            let f = if pressure { &fx.pressure } else { &fx.force };
            if let Some(f) = f {
                let mut sc = walk.scratch.borrow_mut();
                walk.own(self, (e, u), None, &mut sc.own);
                total += f.eval(vars, &sc.own);
            }
        }
        total
    }

    /// The summed force (`pressure`: tank-pressure) term at one sample with its row: its
    /// explicit partials through `explicit`, and through the states, their rows, into
    /// `row` (overwritten).
    pub fn term_row_in(
        &self,
        (vars, u, pressure): (&Vars, &[f64], bool),
        walk: &StateWalk,
        explicit: &mut Explicit<'_>,
        row: &mut [f64],
    ) -> f64 {
        row.fill(0.0);
        let mut sc = walk.scratch.borrow_mut();
        let Scratch { own, du, part, g } = &mut *sc;
        part.resize(row.len(), 0.0);
        let mut total = 0.0;
        let mut dv = [0.0; 7];
        for (e, fx) in self.effects().iter().enumerate() {
            let f = if pressure { &fx.pressure } else { &fx.force };
            let Some(f) = f else { continue };
            walk.own(self, (e, u), None, own);
            g.resize(own.len(), 0.0);
            let v = f.value_partials_into(vars, own, &MODELLED, &mut dv, g);
            total += v;
            walk.row_of(self, e, (&dv, g), None, explicit, du, part);
            row.iter_mut().zip(part.iter()).for_each(|(r, p)| *r += p);
        }
        total
    }
}

/// One effect's terms along consecutive samples `physical` (their `t` in
/// `physical[i][4]`), its states started again where `restart(i)` says (a new log):
/// the force terms (N) and the tank-pressure terms (kPa), at the effect's parameters `u`.
pub fn along(
    effect: &UserEffect,
    physical: &[Vars],
    restart: impl Fn(usize) -> bool,
    u: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let at = [0];
    let terms = Layout {
        effects: std::slice::from_ref(effect),
        at: &at,
        n: effect.params.len(),
    };
    let mut walk = StateWalk::new(&terms, 0);
    let (mut f, mut p) = (Vec::with_capacity(physical.len()), vec![]);
    for (i, x) in physical.iter().enumerate() {
        if i == 0 || restart(i) {
            walk = StateWalk::new(&terms, 0);
        }
        walk.advance(&terms, (x[4], x, u), &mut |_, _, _| {});
        f.push(terms.force_in(x, u, &walk));
        if effect.pressure.is_some() {
            p.push(terms.pressure_in(x, u, &walk));
        }
    }
    (f, p)
}
