//! A fit's user terms with states: the walk of [`crate::effect_file::states`] over
//! [`UserTerms`], and the terms evaluated at its states.

use super::user_terms::UserTerms;
use crate::effect_file::formula::Vars;
pub use crate::effect_file::states::{along, Explicit, Layout, StateWalk, MODELLED};

impl UserTerms {
    /// Whether some effect declares a state.
    pub fn has_states(&self) -> bool {
        self.effects().iter().any(|e| !e.states.is_empty())
    }

    /// The walk's view of these terms.
    pub fn layout(&self) -> Layout<'_> {
        Layout {
            effects: self.effects(),
            at: self.offsets(),
            n: self.n(),
        }
    }

    /// The summed force (N) and tank-pressure (kPa) terms at the sample at time `t` with
    /// variables `vars`: with states, `walk` stepped to that sample first (value only).
    pub fn terms_at(&self, walk: &mut StateWalk, (t, vars, u): (f64, &Vars, &[f64])) -> (f64, f64) {
        if walk.is_empty() {
            return (self.force(vars, u), self.pressure(vars, u));
        }
        walk.advance(&self.layout(), (t, vars, u), &mut |_, _, _| {});
        (
            self.force_in(vars, u, walk),
            self.pressure_in(vars, u, walk),
        )
    }

    /// The summed force term (N) at one sample, the states at `walk`'s.
    pub fn force_in(&self, vars: &Vars, u: &[f64], walk: &StateWalk) -> f64 {
        self.layout().force_in(vars, u, walk)
    }

    /// The summed tank-pressure term (kPa) at one sample, the states at `walk`'s.
    pub fn pressure_in(&self, vars: &Vars, u: &[f64], walk: &StateWalk) -> f64 {
        self.layout().pressure_in(vars, u, walk)
    }

    /// [`Layout::term_row_in`] of these terms.
    pub fn term_row_in(
        &self,
        at: (&Vars, &[f64], bool),
        walk: &StateWalk,
        explicit: &mut Explicit<'_>,
        row: &mut [f64],
    ) -> f64 {
        self.layout().term_row_in(at, walk, explicit, row)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect_file::formula::Vars;
    use crate::effect_file::EffectFile;
    use crate::model::lag::Lag;

    const LAGGED: &str = r#"
[effects.slow-transducer]
kinds = ["pump", "actuator"]
states = { p_m = { rate = "(P_t - p_m) / tau", start = "P_t" } }
pressure = "p_m - P_t"
[effects.slow-transducer.params]
tau = { unit = "s", start = 0.05, min = 0.0005, max = 10.0 }
"#;

    fn terms() -> UserTerms {
        let file = EffectFile::parse(LAGGED, std::path::Path::new("effects.toml")).unwrap();
        UserTerms::of_file(&file.effects, &file, "effects.toml")
    }

    fn input(i: usize) -> (f64, Vars) {
        let t = 0.05 * i as f64 + 0.01 * (i % 3) as f64;
        let p = 100.0 + 30.0 * (0.7 * t).sin() + 5.0 * t;
        (t, [0.0, 0.0, 0.0, p, t, 0.0, 0.0])
    }

    #[test]
    fn a_lag_state_is_the_catalogue_lag_exactly() {
        let t = terms();
        let u = [0.15];
        let mut walk = StateWalk::new(&t.layout(), 0);
        let mut lag = Lag::new(0.15);
        for i in 0..60 {
            let (time, x) = input(i);
            walk.advance(&t.layout(), (time, &x, &u), &mut |_, _, _| {});
            let reading = x[3] + t.pressure_in(&x, &u, &walk);
            let want = lag.step(time, x[3]);
            assert!((reading - want).abs() < 1e-9, "{i}: {reading} vs {want}");
        }
    }

    #[test]
    fn the_rows_are_the_derivatives_of_the_walk() {
        // P_t moved by a lane: dP_t/dlane0 = 1 + 0.01 t; tau is user lane 1
        let t = terms();
        let run = |tau: f64, shift: f64| -> Vec<(f64, Vec<f64>)> {
            let u = [tau];
            let mut walk = StateWalk::new(&t.layout(), 2);
            (0..40)
                .map(|i| {
                    let (time, mut x) = input(i);
                    x[3] += shift * (1.0 + 0.01 * time);
                    let mut explicit = |dv: &Vars, du: &[f64], row: &mut [f64]| {
                        row[0] += dv[3] * (1.0 + 0.01 * time);
                        row[1] += du[0];
                    };
                    walk.advance(&t.layout(), (time, &x, &u), &mut explicit);
                    let mut row = vec![0.0; 2];
                    let v = t.term_row_in((&x, &u, true), &walk, &mut explicit, &mut row);
                    (v, row)
                })
                .collect()
        };
        let base = run(0.15, 0.0);
        let h = 1e-6;
        let (tp, tm) = (run(0.15 + h, 0.0), run(0.15 - h, 0.0));
        let (sp, sm) = (run(0.15, h), run(0.15, -h));
        for i in 0..base.len() {
            let dtau = (tp[i].0 - tm[i].0) / (2.0 * h);
            let dshift = (sp[i].0 - sm[i].0) / (2.0 * h);
            let row = &base[i].1;
            assert!(
                (row[1] - dtau).abs() < 1e-6 * dtau.abs().max(1.0),
                "{i}: {row:?} vs {dtau}"
            );
            assert!((row[0] - dshift).abs() < 1e-6, "{i}: {row:?} vs {dshift}");
        }
    }
}
