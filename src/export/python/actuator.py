# --- actuator (quasi-static, PHYSICS.md section 4, the paper's eq. 6) -------


def actuator_volume(d, *, backend="math"):
    """Gas volume V(d) = V_t + V_d + A_pa d, m^3 (d: actuator extension, m)."""
    return ACTUATOR_V_T + ACTUATOR_V_D + ACTUATOR_AREA * d


def _actuator_pressure(o, d, p_t0_gauge, backend):
    # P(d) = P_eq ((V_t + V_d) / V(d))^n, P_eq = (P_t0 V_t + P0 V_d) / (V_t + V_d)
    p_t0 = ACTUATOR_P0 + p_t0_gauge
    v0 = ACTUATOR_V_T + ACTUATOR_V_D
    p_eq = (p_t0 * ACTUATOR_V_T + ACTUATOR_P0 * ACTUATOR_V_D) / v0
    return p_eq * o.pow(v0 / actuator_volume(d, backend=backend), ACTUATOR_N)


def actuator_force_static(d, p_t0_gauge, *, backend="math"):
    """F_static(d) = A_pa (P(d) - P0), N (ActuatorModel::force_static_at).

    P(d) = P_eq ((V_t + V_d) / (V_t + V_d + A_pa d))^n, P_eq = (P_t0 V_t + P0 V_d) / (V_t + V_d),
    P_t0 = P0 + p_t0_gauge, the tank before the valve opens (Pa gauge); d m.
    """
    o = _ops(backend)
    return ACTUATOR_AREA * (_actuator_pressure(o, d, p_t0_gauge, backend) - ACTUATOR_P0)


def actuator_dforce_dd(d, p_t0_gauge, *, backend="math"):
    """dF_static/dd = -n A_pa^2 P(d) / V(d), N/m (ActuatorModel::dforce_dd_at)."""
    o = _ops(backend)
    p = _actuator_pressure(o, d, p_t0_gauge, backend)
    return -ACTUATOR_N * ACTUATOR_AREA * ACTUATOR_AREA * p / actuator_volume(d, backend=backend)


def actuator_friction(d_dot, *, width=SPEED_WIDTH, backend="math"):
    """Seal and viscous friction F_c sgn(d_dot) + c_v d_dot, N (PHYSICS.md section 4),
    sgn(v) = tanh(v / width) (width m/s; 0: the exact sign). 0 without those effects."""
    o = _ops(backend)
    return ACTUATOR_F_C * _sgn(o, d_dot, width) + ACTUATOR_C_V * d_dot


def actuator_force(d, d_dot, p_t0_gauge, *, width=SPEED_WIDTH, backend="math"):
    """The actuator force while moving quasi-statically, N:
    F = F_static(d) - F_c sgn(d_dot) - c_v d_dot (no leak: see the module's docstring)."""
    return (actuator_force_static(d, p_t0_gauge, backend=backend)
            - actuator_friction(d_dot, width=width, backend=backend))
