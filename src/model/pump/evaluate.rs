//! A pump model file loaded for the controller and the trajectory optimiser: the paper's
//! `F_pump(d, d_dot, P_tank)` and `dF_pump/dd` (used as `F_m^k = F*_m + F*_pump - F^k_pump`).
//!
//! Quasi-static, SI (m, m/s, Pa gauge -> N, N/m). Compression (`d_dot < 0`): the chamber
//! holds the air drawn in at the top of the stroke (`d_max`, the rig's initial pump
//! length) until it reaches the tank pressure, then the valve is open and the chamber
//! sits at the tank pressure (plus cracking). Extension (`d_dot > 0`): friction only.
//! At rest (`d_dot = 0`): the compression gas force without friction.

use super::boyle::BoyleParams;
use super::geometry::Geometry;
use super::stagewise::Stagewise;
use crate::dataset::Kind;
use crate::effect::sgn;
use crate::modelfile::ModelFile;
use crate::units::{ML, MM};
use crate::{Error, Result};

/// A loaded pump model.
#[derive(Debug, Clone, PartialEq)]
pub enum PumpModel {
    /// the Boyle-law model (PHYSICS.md section 3)
    Boyle {
        /// the physical parameters
        params: BoyleParams,
        /// pump length at the top of a stroke, where the chamber holds P0, m
        d_max: f64,
    },
    /// the paper's stage-wise polynomials
    Stagewise(Stagewise),
}

fn file_err(m: &ModelFile, message: String) -> Error {
    Error::ModelFile {
        path: format!("pump/v{:04}.json", m.version).into(),
        message,
    }
}

/// The physical parameters of a boyle model file, SI (absent effects take their baseline).
pub fn boyle_params(m: &ModelFile) -> Result<BoyleParams> {
    let rig = m
        .rig
        .check(std::path::Path::new("rig.toml (in the model file)"))?;
    let need = |name: &str| {
        m.value(name)
            .filter(|v| v.is_finite())
            .ok_or_else(|| file_err(m, format!("a boyle pump model needs parameter `{name}`")))
    };
    let (l2, l1) = (need("l2")? * MM, need("l1")? * MM);
    if !(l2 < l1) {
        return Err(file_err(
            m,
            format!("l2 ({}) must be below l1 ({})", l2 / MM, l1 / MM),
        ));
    }
    let mut params = BoyleParams {
        p0: rig.p0,
        v_t: need("V_t")? * ML,
        geometry: Geometry::new(need("bore1")? * MM, need("bore2")? * MM, l2, l1, 0.0),
        f_c: 0.0,
        c_v: 0.0,
        dp_c: 0.0,
        n: 1.0,
        leak_rate: 0.0,
    };
    // each effect the file lists, its parameters in SI read by their catalogue names
    // (absent: the row's baseline); the offsets, lags and other kinds' effects set nothing
    for &e in &m.effects {
        let specs = e.params(Kind::Pump);
        let si = |i: usize| {
            let s = &specs[i];
            Ok::<f64, ()>(
                m.value(s.name)
                    .filter(|v| v.is_finite())
                    .unwrap_or(s.baseline)
                    * s.to_si,
            )
        };
        let _ = params.set_effect(e, si);
    }
    Ok(params)
}

/// The coefficients of a stagewise model file, SI.
pub fn stagewise_params(m: &ModelFile) -> Result<Stagewise> {
    let rig = m
        .rig
        .check(std::path::Path::new("rig.toml (in the model file)"))?;
    let need = |name: &str| {
        m.value(name).filter(|v| v.is_finite()).ok_or_else(|| {
            file_err(
                m,
                format!("a stagewise pump model needs parameter `{name}`"),
            )
        })
    };
    let (l2, l1) = (need("l2")? * MM, need("l1")? * MM);
    // file units: d in mm
    let closed = [
        need("m1")? / MM,
        need("b1")?,
        need("m2")? / MM,
        need("b2")?,
        need("c1")? / (MM * MM),
        need("c2")? / MM,
        need("c3")?,
    ];
    let open = [need("c4")? / (MM * MM), need("c5")? / MM, need("c6")?];
    let d_min = m.pump_extra()?.d_min_mm.map(|v| v * MM).unwrap_or(0.0);
    Ok(Stagewise {
        l2,
        l1,
        closed,
        open,
        f_ext: m.value("F_ext").unwrap_or(0.0),
        geometry: Geometry::new(rig.pump_bore1, rig.pump_bore2, l2, l1, 0.0),
        d_max: rig.pump_initial_length,
        d_min,
    })
}

impl PumpModel {
    /// Load a pump model file (`boyle` or `stagewise`).
    pub fn from_model_file(m: &ModelFile) -> Result<PumpModel> {
        if m.kind != crate::dataset::Kind::Pump {
            return Err(file_err(
                m,
                format!("a {} model file, not a pump one", m.kind.name()),
            ));
        }
        match m.model.as_str() {
            "boyle" => {
                let rig = m
                    .rig
                    .check(std::path::Path::new("rig.toml (in the model file)"))?;
                Ok(PumpModel::Boyle {
                    params: boyle_params(m)?,
                    d_max: rig.pump_initial_length,
                })
            }
            "stagewise" => Ok(PumpModel::Stagewise(stagewise_params(m)?)),
            other => Err(file_err(
                m,
                format!("pump model `{other}` is not one this sysid evaluates (boyle, stagewise)"),
            )),
        }
    }

    /// Boyle: chamber pressure (absolute) compressing at `d`, and whether the valve is open.
    fn boyle_chamber(p: &BoyleParams, d_max: f64, d: f64, p_tank_gauge: f64) -> (f64, bool) {
        let g = &p.geometry;
        let closed = p.p0 * (g.volume(d_max) / g.volume(d)).powf(p.n);
        let open = p.p0 + p_tank_gauge + p.dp_c;
        if closed >= open {
            (open, true)
        } else {
            (closed, false)
        }
    }

    /// The pump force on the leg, compressive positive, N, at length `d` (m), rate
    /// `d_dot` (m/s; negative while compressing) and tank gauge pressure (Pa).
    pub fn force(&self, d: f64, d_dot: f64, p_tank_gauge: f64) -> f64 {
        let v = -d_dot;
        let sgn = sgn(v);
        match self {
            PumpModel::Boyle { params: p, d_max } => {
                let friction = p.f_c * sgn + p.c_v * v;
                if d_dot > 0.0 {
                    return friction;
                }
                let (pc, _) = Self::boyle_chamber(p, *d_max, d, p_tank_gauge);
                (pc - p.p0) * p.geometry.area(d) + friction
            }
            PumpModel::Stagewise(s) => {
                if d_dot > 0.0 {
                    return s.f_ext;
                }
                s.compression(d, s.knee(p_tank_gauge))
            }
        }
    }

    /// `dF/dd` of [`PumpModel::force`] at fixed `d_dot` and tank pressure, N/m.
    pub fn dforce_dd(&self, d: f64, d_dot: f64, p_tank_gauge: f64) -> f64 {
        if d_dot > 0.0 {
            return 0.0;
        }
        match self {
            PumpModel::Boyle { params: p, d_max } => {
                let g = &p.geometry;
                let (pc, open) = Self::boyle_chamber(p, *d_max, d, p_tank_gauge);
                let dp = if open {
                    0.0
                } else {
                    -p.n * pc * g.area(d) / g.volume(d)
                };
                dp * g.area(d) + (pc - p.p0) * g.darea_dd(d)
            }
            PumpModel::Stagewise(s) => s.dcompression_dd(d, s.knee(p_tank_gauge)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boyle() -> PumpModel {
        PumpModel::Boyle {
            params: BoyleParams {
                p0: 101_325.0,
                v_t: 200e-6,
                geometry: Geometry::new(0.014, 0.017, 0.05, 0.056, 1.5e-6),
                f_c: 1.5,
                c_v: 50.0,
                dp_c: 12e3,
                n: 1.15,
                leak_rate: 0.0,
            },
            d_max: 0.104,
        }
    }

    #[test]
    fn analytic_dforce_dd_matches_central_differences() {
        let m = boyle();
        for p in [0.0, 50e3, 150e3, 250e3] {
            for k in 1..100 {
                let d = 0.004 + 0.001 * k as f64 + 0.00037;
                let h = 1e-7;
                let fd = (m.force(d + h, -0.01, p) - m.force(d - h, -0.01, p)) / (2.0 * h);
                let an = m.dforce_dd(d, -0.01, p);
                // a kink (valve opening, transition ends) inside the step spoils the difference
                let kink = (m.force(d + h, -0.01, p) - 2.0 * m.force(d, -0.01, p)
                    + m.force(d - h, -0.01, p))
                .abs()
                    > 1e-6;
                if !kink {
                    assert!(
                        (fd - an).abs() <= 1e-5 * an.abs().max(1.0),
                        "p {p} d {d}: {fd} vs {an}"
                    );
                }
            }
        }
    }

    #[test]
    fn compression_is_capped_by_the_tank_and_extension_only_rubs() {
        let m = boyle();
        let p = 150e3;
        let f = m.force(0.01, -0.01, p);
        let a2 = std::f64::consts::PI * 0.017f64.powi(2) / 4.0;
        assert!(
            (f - ((p + 12e3) * a2 + 1.5 + 50.0 * 0.01)).abs() < 1e-9,
            "{f}"
        );
        assert!((m.force(0.05, 0.01, p) - (-1.5 - 0.5)).abs() < 1e-12);
        assert!(m.force(0.1, -0.01, p) < 10.0);
    }
}
