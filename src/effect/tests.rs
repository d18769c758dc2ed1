//! The catalogue's rows hold together: names, applicability, the [`Param`] constants, and
//! each parameter's bounds, start and transform.

use super::param::ALL_PARAMS;
use super::*;

#[test]
fn names_round_trip() {
    for e in Effect::ALL {
        assert_eq!(Effect::from_name(e.name()), Some(e));
    }
}

#[test]
fn lists_refuse_effects_of_other_kinds() {
    assert!(Effect::parse_list("valve-delay", Kind::Pump).is_err());
    assert_eq!(
        Effect::parse_list("leak, seal-friction", Kind::Pump).unwrap(),
        vec![Effect::SealFriction, Effect::Leak]
    );
    let e = Effect::parse_list("seal-fiction", Kind::Pump).unwrap_err();
    assert!(
        e.contains("seal-fiction") && e.contains("seal-friction"),
        "{e}"
    );
}

#[test]
fn applicability_is_the_rows_kinds() {
    // the effects of each kind in catalogue order, by their stable names
    let of = |kind| -> String {
        let names: Vec<&str> = Effect::ALL
            .into_iter()
            .filter(|e| e.applies_to(kind))
            .map(Effect::name)
            .collect();
        names.join(" ")
    };
    assert_eq!(
        of(Kind::Pump),
        "seal-friction viscous-friction dead-volume valve-cracking polytropic leak load-cell-offset sensor-lag"
    );
    assert_eq!(
        of(Kind::Actuator),
        "seal-friction viscous-friction dead-volume polytropic leak actuator-leak load-cell-offset sensor-lag"
    );
    assert_eq!(
        of(Kind::Transient),
        "valve-delay pressure-dependence line-resonance load-cell-offset sensor-lag"
    );
    for e in Effect::ALL {
        for k in Kind::ALL {
            assert_eq!(e.applies_to(k), !e.params(k).is_empty(), "{e} {k:?}");
        }
    }
}

#[test]
fn every_parameter_of_every_row_has_one_param_constant() {
    for e in Effect::ALL {
        let longest = Kind::ALL.iter().map(|k| e.params(*k).len()).max().unwrap();
        for i in 0..longest {
            let n = ALL_PARAMS.iter().filter(|p| **p == Param(e, i)).count();
            assert_eq!(n, 1, "{e} parameter {i}");
        }
    }
    for p in ALL_PARAMS {
        assert!(
            Kind::ALL.iter().any(|k| p.spec(*k).is_some()),
            "{p:?} names no parameter of any kind"
        );
    }
}

#[test]
fn each_parameter_is_a_consistent_row() {
    for e in Effect::ALL {
        for k in Kind::ALL {
            for s in e.params(k) {
                let at = format!("{e} {k:?} {}", s.name);
                assert!(s.lower <= s.nominal && s.nominal <= s.upper, "{at}");
                assert!(s.scale > 0.0 && s.to_si > 0.0, "{at}");
                // the pump and actuator fits have no data rule of their own
                assert!(k == Kind::Transient || s.start != Start::Data, "{at}");
                // a value's solver variable maps back to it
                let x = s.solver_of(s.nominal);
                if s.nominal != 0.0 {
                    assert!((s.file_value(x).0 / s.nominal - 1.0).abs() < 1e-12, "{at}");
                    assert!((s.value(x) / s.nominal - 1.0).abs() < 1e-12, "{at}");
                }
            }
        }
    }
}

#[test]
fn the_transforms_hold_what_the_fitters_hold() {
    let tau = |k| Param(Effect::Leak, 0).spec(k).unwrap();
    // the pump's leak: a rate, started at no more than 1 / lower, recorded as 1 / x
    assert_eq!(tau(Kind::Pump).solver_of(0.5), 1.0);
    assert_eq!(tau(Kind::Pump).file_value(0.25), (4.0, -16.0));
    // the actuator's: a rate of either sign, 0 an infinite tau, recorded at most `upper`
    let a = tau(Kind::Actuator);
    assert_eq!(a.solver_start(None), Some(0.0));
    assert_eq!(a.value(0.0), f64::INFINITY);
    assert_eq!(a.file_value(-1.0).0, a.upper);
    // the actuator's n and the line by magnitude, with the sign as the derivative
    let n = Param(Effect::Polytropic, 0).spec(Kind::Actuator).unwrap();
    assert_eq!(n.file_value(-1.2), (1.2, -1.0));
    assert_eq!(n.solver_start(Some(1.3)), Some(1.3));
    assert_eq!(n.solver_start(None), Some(1.0));
    let f_r = Param(Effect::LineResonance, 0)
        .spec(Kind::Transient)
        .unwrap();
    assert_eq!((f_r.si(-40.0), f_r.solver_start(None)), (40.0, None));
}
