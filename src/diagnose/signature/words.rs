//! What a signature term means, in words that follow its coefficient's sign in the kind's
//! convention (STYLE.md: words follow the numbers).
//!
//! The coefficient `c` is the residual's (measured minus model) on the term: the model
//! lacks `c x term`. In both moving kinds the force channel is the force the piston
//! exerts along `+d`: the pump's compressive force is its gas pushing the tester back out,
//! the actuator's push is along its extension (PHYSICS.md sections 3 and 4). Friction and
//! damping act against the motion, `-F_c sgn(dd/dt)` and `-c_v dd/dt` in either kind (the
//! pump's `F_c sgn(v_c) + c_v v_c` with `v_c = -dd/dt`, the actuator's
//! `-F_c sgn(dd/dt) - c_v dd/dt`), so missing friction leaves a negative coefficient on
//! `sgn(v)` and missing damping a negative one on `v`; a positive one is a force along the
//! motion, the opposite of friction. A spring on the piston, `k (d_0 - d)` along `+d`,
//! leaves `-k` on `d`. A lagging sensor reads `y(t - tau) ~ y - tau dy/dt`, so a lag
//! leaves `-tau` on a rate (`dP_t/dt`, `dF/dt`). Where the sign has no meaning of its own
//! the sentence is the same for both.

use super::super::signature::sig3;

/// Which term of the library a [`super::terms::Term`] is, for its sentence of physics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum What {
    /// `1`: a constant
    Offset,
    /// `sgn(v)`: the direction of motion
    Direction,
    /// `v = dd/dt`
    Velocity,
    /// `d`
    Position,
    /// `A(d)`, the piston area
    Area,
    /// `P_c`, the modelled chamber gauge pressure
    ChamberPressure,
    /// `P_c*sgn(v)`
    PressureFriction,
    /// `P_c*v`
    PressureDamping,
    /// `P_t`, the tank gauge pressure
    TankPressure,
    /// `P_t*sgn(v)`
    TankFriction,
    /// `t` within a pump or actuator log
    Drift,
    /// `stroke`, the stroke's index within its log
    StrokeDrift,
    /// `dP_t/dt`
    TankRate,
    /// `t` within a transient log
    TransientDrift,
    /// `t-t_e`, time since the valve edge
    SinceEdge,
    /// `P_t0`, the log's initial tank pressure
    SupplyPressure,
    /// `dF/dt`, the modelled force's rate
    ForceRate,
    /// `1[regime]`, an offset while in the named regime
    Regime(String),
}

/// `yes` when `c` is positive (or zero), else `no`.
fn by_sign<'a>(c: f64, yes: &'a str, no: &'a str) -> &'a str {
    if c >= 0.0 {
        yes
    } else {
        no
    }
}

impl What {
    /// What the residual holding `coef x term` on `channel` (`force` or `pressure`) would
    /// mean, in the kind's sign convention (the module's page).
    pub fn physics(&self, channel: &str, coef: f64) -> String {
        let c = coef;
        if channel == "pressure" {
            return self.on_pressure(c);
        }
        let along = "a force along the motion";
        match self {
            What::Offset => format!(
                "a constant offset, as a tare error of the sensor leaves (it reads {})",
                by_sign(c, "high", "low")
            ),
            What::Direction if c < 0.0 => {
                "friction of constant size that flips with the motion: seal friction".into()
            }
            What::Direction => format!("{along}, the opposite of friction (which acts against it): a friction the model holds too large, or a force that drives the motion"),
            What::Velocity if c < 0.0 => "damping: viscous friction".into(),
            What::Velocity => format!("friction that falls with speed (Stribeck, or velocity weakening): {along} that grows with speed, the opposite of damping"),
            What::Position if c < 0.0 => "a force that falls as d grows: a spring on the piston, or a gain error of the displacement".into(),
            What::Position => "a force that grows with position: the opposite of a spring on the piston (a negative stiffness), or a gain error of the displacement".into(),
            What::Area => format!(
                "a pressure of about {} kPa acting on the piston that the model lacks: the chamber's pressure {} the model's, or the ambient {} the rig's",
                sig3(1e3 * c),
                by_sign(c, "above", "below"),
                by_sign(c, "below", "above")
            ),
            What::ChamberPressure if c < 0.0 => "a gain error of the modelled chamber force, the data's smaller: less area, a dead volume, or gas softer than the model's".into(),
            What::ChamberPressure => "a gain error of the modelled chamber force, the data's larger: more area, or gas stiffer than the model's (a polytropic index above it)".into(),
            What::PressureFriction if c < 0.0 => "friction that grows with pressure".into(),
            What::PressureFriction => format!("{along} that grows with pressure, the opposite of friction: friction that falls as the pressure rises"),
            What::PressureDamping if c < 0.0 => "damping that grows with pressure".into(),
            What::PressureDamping => format!("{along} that grows with pressure and speed, the opposite of damping: friction that falls with speed, more so at high pressure"),
            What::TankPressure => format!(
                "a force that {} with the tank pressure: a gain error of a sensor or of the tank's gas",
                by_sign(c, "grows", "falls")
            ),
            What::TankFriction if c < 0.0 => "friction that grows with tank pressure".into(),
            What::TankFriction => format!("{along} that grows with tank pressure, the opposite of friction"),
            What::Drift if c < 0.0 => "a drift down within each log: a sensor warming up, or a slow leak".into(),
            What::Drift => "a drift up within each log: a sensor warming up, not the fall a leak leaves".into(),
            What::StrokeDrift => format!(
                "a drift {} from stroke to stroke: heating, wear, or a state the model resets",
                by_sign(c, "up", "down")
            ),
            What::TankRate => "a force that follows the tank pressure's rate: a lag between the channels, or a flow the model lacks".into(),
            What::TransientDrift => format!("a drift {} within each log", by_sign(c, "up", "down")),
            What::SinceEdge if c < 0.0 => "a force that sags after the valve opens: a leak, or the gas cooling after the fill".into(),
            What::SinceEdge => "a force that creeps up after the valve opens, not the sag a leak or cooling gas leaves: valve timing, or a slow flow still filling".into(),
            What::SupplyPressure => format!(
                "a force that {} with the supply pressure: a gain error, or an area {} the model's",
                by_sign(c, "grows", "falls"),
                by_sign(c, "above", "below")
            ),
            What::ForceRate if c < 0.0 => format!(
                "a lagging load cell or valve: the data trail the model by about {} ms",
                sig3(-1e3 * c)
            ),
            What::ForceRate => format!(
                "the data lead the model by about {} ms, the opposite of a lag: the model's valve opens late",
                sig3(1e3 * c)
            ),
            What::Regime(name) => {
                format!("an offset only while {name}: that phase is modelled wrong")
            }
        }
    }

    /// [`What::physics`] on the tank-pressure channel, where friction and springs mean
    /// nothing: the sensor's offset, gain, drift and lag, else a reading high or low in
    /// proportion to the term.
    fn on_pressure(&self, c: f64) -> String {
        match self {
            What::Offset => format!(
                "a constant offset, as a tare error of the sensor leaves (it reads {})",
                by_sign(c, "high", "low")
            ),
            What::TankPressure => format!(
                "a gain error of the pressure sensor (it reads {} % {}) or of the tank's gas",
                sig3(100.0 * c.abs()),
                by_sign(c, "high", "low")
            ),
            What::Drift | What::TransientDrift if c < 0.0 => "the logged tank pressure falls behind the model within each log: a slow leak, or a sensor drifting".into(),
            What::Drift | What::TransientDrift => "the logged tank pressure runs ahead of the model within each log: a sensor drifting, not the fall a leak leaves".into(),
            What::TankRate if c < 0.0 => format!(
                "a lagging pressure sensor: its reading trails the tank by about {} s",
                sig3(-c)
            ),
            What::TankRate => format!(
                "the reading leads the model by about {} s, the opposite of a lagging sensor: the model's tank fills or empties late",
                sig3(c)
            ),
            What::Regime(name) => {
                format!("an offset only while {name}: that phase is modelled wrong")
            }
            _ => format!(
                "the logged tank pressure reads {} than the model in proportion to it: a dependence the tank's model lacks",
                by_sign(c, "higher", "lower")
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_and_damping_read_so_only_against_the_motion() {
        let seal = What::Direction.physics("force", -0.8);
        assert!(seal.contains("seal friction"), "{seal}");
        let along = What::Direction.physics("force", 0.8);
        assert!(
            along.contains("the opposite of friction") && !along.contains("seal friction"),
            "{along}"
        );
        assert_eq!(
            What::Velocity.physics("force", -0.05),
            "damping: viscous friction"
        );
        let weak = What::Velocity.physics("force", 0.1);
        assert!(
            weak.contains("friction that falls with speed") && !weak.contains("damping:"),
            "{weak}"
        );
        for w in [
            What::PressureFriction,
            What::PressureDamping,
            What::TankFriction,
        ] {
            let (neg, pos) = (w.physics("force", -0.01), w.physics("force", 0.01));
            assert!(!neg.contains("opposite"), "{neg}");
            assert!(pos.contains("opposite"), "{pos}");
        }
    }

    #[test]
    fn lags_read_from_a_negative_rate_coefficient() {
        let lag = What::TankRate.physics("pressure", -0.15);
        assert!(lag.contains("trails the tank by about 0.150 s"), "{lag}");
        let lead = What::TankRate.physics("pressure", 0.15);
        assert!(lead.contains("opposite of a lagging sensor"), "{lead}");
        let delay = What::ForceRate.physics("force", -0.012);
        assert!(
            delay.contains("trail the model by about 12.0 ms"),
            "{delay}"
        );
    }

    #[test]
    fn the_pressure_channel_never_reads_friction() {
        for w in [
            What::Direction,
            What::Velocity,
            What::Position,
            What::PressureFriction,
            What::TankFriction,
        ] {
            for c in [-1.0, 1.0] {
                let s = w.physics("pressure", c);
                assert!(
                    !s.contains("friction") && !s.contains("spring"),
                    "{w:?}: {s}"
                );
            }
        }
    }
}
