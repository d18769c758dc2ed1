# --- lumped pneumatic force (the paper's eq. 9, PneumaticModel) -------------


def pneumatic_force(d, d_dot, p_tank_gauge, valve_open, delta, *, width=SPEED_WIDTH,
                    actuator_zero=ACTUATOR_ZERO, backend="math"):
    """F_pneu on the leg, pushing apart positive, N (PneumaticModel::force):

    F_static(d - actuator_zero, p_tank_gauge) delta   valve open and d_dot >= 0,
    0                                                  valve shut and d_dot > 0,
    F_pump(d, d_dot, p_tank_gauge)                     otherwise (compressing, at rest).

    d is the pump length (m), actuator_zero the pump length where the actuator is fully
    retracted (m); with the valve open p_tank_gauge is the tank just before it opened.
    delta is the transient's output: transient_output(x) of the state integrated with
    transient_rhs since the valve opened, or transient_delta(t_since_open, p) on numbers.
    valve_open: a bool, 0/1 or a CasADi expression (nonzero: open).
    """
    o = _ops(backend)
    pushes = o.logic_and(valve_open, d_dot >= 0.0)
    act = actuator_force_static(d - actuator_zero, p_tank_gauge, backend=backend) * delta
    pump = pump_force(d, d_dot, p_tank_gauge, width=width, backend=backend)
    return o.if_else(pushes, act, o.if_else(d_dot > 0.0, 0.0, pump))


def pneumatic_dforce_dd(d, d_dot, p_tank_gauge, valve_open, delta, *,
                        actuator_zero=ACTUATOR_ZERO, backend="math"):
    """dF_pneu/dd at fixed d_dot, valve state and delta, N/m (PneumaticModel::dforce_dd):
    dF_static/dd delta with the actuator pushing, 0 extending shut, dF_pump/dd otherwise."""
    o = _ops(backend)
    pushes = o.logic_and(valve_open, d_dot >= 0.0)
    act = actuator_dforce_dd(d - actuator_zero, p_tank_gauge, backend=backend) * delta
    pump = pump_dforce_dd(d, d_dot, p_tank_gauge, backend=backend)
    return o.if_else(pushes, act, o.if_else(d_dot > 0.0, 0.0, pump))
