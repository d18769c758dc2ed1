//! The library of named terms a residual is regressed on (issue 9, part 1), built from an
//! [`Evaluation`]'s measured and modelled variables, each with its unit and the physics it
//! stands for.
//!
//! Conventions (PHYSICS.md section 3): `v = dd/dt` in mm/s and `sgn(v)` its sign (0 at
//! rest); `d` mm, `A(d)` mm^2, `P_c` the modelled chamber gauge pressure and `P_t` the
//! measured tank gauge pressure in kPa, `t` s within its log, `stroke` the stroke's index
//! within its log (0, 1, ...). The subjects sign their speed with the motion the test is
//! about (the pump compressing, `dd/dt < 0`), so `v`'s sign is taken from `d` itself.

use super::words::What;
use crate::diagnose::evidence::var;
use crate::diagnose::subject::Evaluation;

/// Names of the variables the signature adds to an [`Evaluation`] where a subject can
/// compute them.
pub mod extra {
    /// the model's chamber gauge pressure, kPa
    pub const P_C: &str = "chamber pressure (kPa)";
    /// the piston area at d, mm^2
    pub const AREA: &str = "piston area A(d) (mm^2)";
}

/// One named term of the library, aligned with the evaluation's samples.
#[derive(Debug, Clone)]
pub struct Term {
    /// its name as the issue spells it (`P_c*sgn(v)`, `1`, `1[valve open]`)
    pub name: String,
    /// the term's own unit (`kPa`, `mm/s`, `` for a pure number)
    pub unit: &'static str,
    /// the term in words, for the sentence of physics ("chamber gauge pressure x direction of motion")
    pub words: String,
    /// what it would mean if the residual held it, read by channel and by the sign of its
    /// coefficient ([`What::physics`])
    pub what: What,
    /// its value at each sample
    pub values: Vec<f64>,
}

impl Term {
    fn new(name: &str, unit: &'static str, words: &str, what: What, values: Vec<f64>) -> Term {
        Term {
            name: name.to_string(),
            unit,
            words: words.to_string(),
            what,
            values,
        }
    }
}

/// The term matrix of an evaluation: names and columns, in library order. This is the
/// table other tools (a residual table) append beside the residuals.
pub fn terms(e: &Evaluation) -> Vec<(String, Vec<f64>)> {
    library(e).into_iter().map(|t| (t.name, t.values)).collect()
}

/// Per sample, the index of the stroke within its log: a stroke begins where the motion
/// turns to the test's direction (`direction = +1`) after moving the other way.
pub fn stroke_index(e: &Evaluation) -> Vec<f64> {
    let Some(dir) = e.variable(var::DIRECTION) else {
        return vec![0.0; e.force_residual.len()];
    };
    let mut out = Vec::with_capacity(dir.len());
    let (mut file, mut k, mut last) = (usize::MAX, 0usize, 0.0f64);
    for (i, &s) in dir.iter().enumerate() {
        let f = e.file.get(i).copied().unwrap_or(0);
        if f != file {
            (file, k, last) = (f, 0, 0.0);
        }
        if s > 0.0 && last < 0.0 {
            k += 1;
        }
        if s != 0.0 {
            last = s;
        }
        out.push(k as f64);
    }
    out
}

/// The stroke rate, Hz: strokes per second of log, over the logs that hold at least two.
pub fn stroke_rate(e: &Evaluation) -> Option<f64> {
    let idx = stroke_index(e);
    let (mut strokes, mut seconds) = (0.0, 0.0);
    let mut i = 0;
    while i < idx.len() {
        let f = e.file.get(i).copied().unwrap_or(0);
        let j = (i..idx.len())
            .find(|&j| e.file.get(j).copied().unwrap_or(0) != f)
            .unwrap_or(idx.len());
        // whole strokes only: from the first stroke's start to the last one's
        let first = (i..j).find(|&k| idx[k] >= 1.0);
        let last = (i + 1..j).rev().find(|&k| idx[k] > idx[k - 1]);
        if let (Some(a), Some(b)) = (first, last) {
            let n = idx[b] - idx[a];
            if n >= 2.0 && e.time[b] > e.time[a] {
                strokes += n;
                seconds += e.time[b] - e.time[a];
            }
        }
        i = j;
    }
    (seconds > 0.0).then(|| strokes / seconds)
}

/// `+1` when the subject's speed has the sign of `dd/dt`, `-1` when the opposite (the pump).
fn speed_sign(e: &Evaluation) -> f64 {
    let (Some(speed), Some(d)) = (e.variable(var::SPEED), e.variable(var::D)) else {
        return 1.0;
    };
    let mut s = 0.0;
    for i in 1..d.len().saturating_sub(1) {
        if e.file[i - 1] == e.file[i + 1] {
            s += speed[i] * (d[i + 1] - d[i - 1]);
        }
    }
    if s < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// Rate of change of `x` per second within each file: the least-squares slope over
/// `2 h + 1` samples (h = 5 keeps a pressure sensor's noise from dominating it).
fn rate(e: &Evaluation, x: &[f64], h: usize) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let (mut a, mut b) = (i.saturating_sub(h), (i + h).min(n - 1));
            while e.file[a] != e.file[i] {
                a += 1;
            }
            while e.file[b] != e.file[i] {
                b -= 1;
            }
            let m = (b - a + 1) as f64;
            let mt = e.time[a..=b].iter().sum::<f64>() / m;
            let mx = x[a..=b].iter().sum::<f64>() / m;
            let (mut stt, mut stx) = (0.0, 0.0);
            for k in a..=b {
                stt += (e.time[k] - mt).powi(2);
                stx += (e.time[k] - mt) * (x[k] - mx);
            }
            if stt > 0.0 {
                stx / stt
            } else {
                0.0
            }
        })
        .collect()
}

fn product(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x * y).collect()
}

/// The library for an evaluation: every term its variables allow, in a fixed order.
/// Pump and actuator: `1`, `sgn(v)`, `v`, `d`, `A(d)`, `P_c`, `P_c*sgn(v)`, `P_c*v`,
/// `P_t`, `P_t*sgn(v)`, `t`, `stroke`, `dP_t/dt`, then `1[regime]` per regime. Transient:
/// `1`, `t`, `t-t_e` (time since the valve edge), `P_t0`, `dF/dt` (the model's force
/// rate: a lagging load cell), then the regimes.
pub fn library(e: &Evaluation) -> Vec<Term> {
    let n = e.force_residual.len();
    let mut out = vec![Term::new("1", "", "", What::Offset, vec![1.0; n])];
    let get = |name: &str| e.variable(name).filter(|v| v.len() == n);
    if let (Some(dir), Some(speed)) = (get(var::DIRECTION), get(var::SPEED)) {
        motion_terms(e, dir, speed, &mut out);
    } else {
        transient_terms(e, &mut out);
    }
    regime_terms(e, &mut out);
    out
}

/// The variable `name` of `e`, when it has one value per force residual.
fn column<'a>(e: &'a Evaluation, name: &str) -> Option<&'a [f64]> {
    e.variable(name)
        .filter(|v| v.len() == e.force_residual.len())
}

/// The terms of a moving piston (pump, actuator): `sgn(v)`, `v`, `d`, `A(d)`, `P_c`,
/// `P_c*sgn(v)`, `P_c*v`, `P_t`, `P_t*sgn(v)`, `t`, `stroke`, `dP_t/dt`, with `v` =
/// dd/dt whatever the subject's own sign of speed.
fn motion_terms(e: &Evaluation, dir: &[f64], speed: &[f64], out: &mut Vec<Term>) {
    let get = |name: &str| column(e, name);
    let s = speed_sign(e);
    let v: Vec<f64> = speed.iter().map(|x| s * x).collect();
    let sgn: Vec<f64> = dir.iter().map(|x| s * x).collect();
    out.push(Term::new(
        "sgn(v)",
        "",
        "direction of motion sgn(dd/dt)",
        What::Direction,
        sgn.clone(),
    ));
    out.push(Term::new(
        "v",
        "mm/s",
        "velocity dd/dt",
        What::Velocity,
        v.clone(),
    ));
    if let Some(d) = get(var::D) {
        out.push(Term::new(
            "d",
            "mm",
            "position d",
            What::Position,
            d.to_vec(),
        ));
    }
    if let Some(a) = get(extra::AREA) {
        out.push(Term::new(
            "A(d)",
            "mm^2",
            "piston area A(d)",
            What::Area,
            a.to_vec(),
        ));
    }
    if let Some(pc) = get(extra::P_C) {
        out.push(Term::new(
            "P_c",
            "kPa",
            "chamber gauge pressure",
            What::ChamberPressure,
            pc.to_vec(),
        ));
        out.push(Term::new(
            "P_c*sgn(v)",
            "kPa",
            "chamber gauge pressure x direction of motion",
            What::PressureFriction,
            product(pc, &sgn),
        ));
        out.push(Term::new(
            "P_c*v",
            "kPa*mm/s",
            "chamber gauge pressure x velocity",
            What::PressureDamping,
            product(pc, &v),
        ));
    }
    if let Some(pt) = get(var::PRESSURE) {
        out.push(Term::new(
            "P_t",
            "kPa",
            "tank gauge pressure",
            What::TankPressure,
            pt.to_vec(),
        ));
        out.push(Term::new(
            "P_t*sgn(v)",
            "kPa",
            "tank gauge pressure x direction of motion",
            What::TankFriction,
            product(pt, &sgn),
        ));
    }
    out.push(Term::new(
        "t",
        "s",
        "time within the log",
        What::Drift,
        e.time.clone(),
    ));
    out.push(Term::new(
        "stroke",
        "stroke",
        "stroke number",
        What::StrokeDrift,
        stroke_index(e),
    ));
    if let Some(pt) = get(var::PRESSURE) {
        out.push(Term::new(
            "dP_t/dt",
            "kPa/s",
            "rate of change of the tank pressure",
            What::TankRate,
            rate(e, pt, 5),
        ));
    }
}

/// The terms of a valve transient: `t`, `t-t_e`, `P_t0`, `dF/dt`.
fn transient_terms(e: &Evaluation, out: &mut Vec<Term>) {
    let get = |name: &str| column(e, name);
    out.push(Term::new(
        "t",
        "s",
        "time within the log",
        What::TransientDrift,
        e.time.clone(),
    ));
    if let Some(x) = get(var::SINCE_EDGE) {
        out.push(Term::new(
            "t-t_e",
            "s",
            "time since the valve edge",
            What::SinceEdge,
            x.to_vec(),
        ));
    }
    if let Some(x) = get(var::P0_LOG) {
        out.push(Term::new(
            "P_t0",
            "kPa",
            "the log's initial tank pressure",
            What::SupplyPressure,
            x.to_vec(),
        ));
    }
    if let Some(x) = get(var::DFDT) {
        out.push(Term::new(
            "dF/dt",
            "N/s",
            "rate of change of the modelled force",
            What::ForceRate,
            x.to_vec(),
        ));
    }
}

/// `1[regime]`: an offset per regime.
fn regime_terms(e: &Evaluation, out: &mut Vec<Term>) {
    for (k, name) in e.regime_names.iter().enumerate() {
        let col = e
            .regime
            .iter()
            .map(|&r| f64::from(u8::from(r as usize == k)))
            .collect();
        out.push(Term::new(
            &format!("1[{name}]"),
            "",
            &format!("while {name}"),
            What::Regime(name.clone()),
            col,
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::subject::Variable;

    /// Two logs of a triangle wave in d: down (compressing, pump-like) then up.
    fn pumpish() -> Evaluation {
        let mut e = Evaluation::default();
        let (mut d, mut dir, mut speed) = (vec![], vec![], vec![]);
        for f in 0..2 {
            for i in 0..400 {
                let ph = i % 100;
                let (x, s) = if ph < 50 {
                    (50.0 - ph as f64, 1.0)
                } else {
                    (ph as f64 - 50.0, -1.0)
                };
                d.push(x);
                dir.push(s);
                speed.push(s * 100.0);
                e.time.push(i as f64 * 0.01);
                e.file.push(f);
                e.force_residual.push(0.0);
                e.push_regime(if s > 0.0 { "stage 1" } else { "extension" });
            }
        }
        e.variables = vec![
            Variable::new(var::DIRECTION, dir),
            Variable::new(var::SPEED, speed),
            Variable::new(var::D, d),
        ];
        e
    }

    #[test]
    fn the_pump_moves_with_negative_dd_dt_while_compressing() {
        let e = pumpish();
        let lib = library(&e);
        let sgn = &lib.iter().find(|t| t.name == "sgn(v)").unwrap().values;
        assert_eq!(sgn[10], -1.0, "compressing: d falls");
        assert_eq!(sgn[60], 1.0);
    }

    #[test]
    fn strokes_count_within_each_log_and_give_the_rate() {
        let e = pumpish();
        let idx = stroke_index(&e);
        assert_eq!(idx[0], 0.0);
        assert_eq!(idx[399], 3.0);
        assert_eq!(idx[400], 0.0, "a new log starts again at 0");
        // one stroke per 100 samples of 10 ms
        let r = stroke_rate(&e).unwrap();
        assert!((r - 1.0).abs() < 1e-9, "{r}");
    }

    #[test]
    fn the_term_matrix_names_the_regimes() {
        let names: Vec<String> = terms(&pumpish()).into_iter().map(|t| t.0).collect();
        assert!(names.contains(&"1[stage 1]".to_string()), "{names:?}");
        assert_eq!(names[0], "1");
    }
}
