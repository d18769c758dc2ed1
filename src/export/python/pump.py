# --- pump (Boyle-law check-valve model, PHYSICS.md section 3) ---------------


def pump_area(d, *, backend="math"):
    """Active area A(d), m^2: A2 for d <= l2, A1 for d > l1, linear between."""
    o = _ops(backend)
    between = PUMP_A2 + (PUMP_A1 - PUMP_A2) * (d - PUMP_L2) / (PUMP_L1 - PUMP_L2)
    return o.if_else(d <= PUMP_L2, PUMP_A2, o.if_else(d > PUMP_L1, PUMP_A1, between))


def pump_darea_dd(d, *, backend="math"):
    """dA/dd, m: (A1 - A2) / (l1 - l2) inside the transition l2 < d <= l1, else 0."""
    o = _ops(backend)
    inside = o.logic_and(d > PUMP_L2, d <= PUMP_L1)
    return o.if_else(inside, (PUMP_A1 - PUMP_A2) / (PUMP_L1 - PUMP_L2), 0.0)


def pump_volume(d, *, backend="math"):
    """Chamber volume V(d) = V_c + integral_0^d A(s) ds, m^3."""
    o = _ops(backend)
    x = d - PUMP_L2
    v1 = PUMP_A2 * PUMP_L1 + 0.5 * (PUMP_A1 - PUMP_A2) * (PUMP_L1 - PUMP_L2)
    swept = o.if_else(
        d <= PUMP_L2,
        PUMP_A2 * d,
        o.if_else(
            d <= PUMP_L1,
            PUMP_A2 * d + 0.5 * (PUMP_A1 - PUMP_A2) * x * x / (PUMP_L1 - PUMP_L2),
            v1 + PUMP_A1 * (d - PUMP_L1),
        ),
    )
    return PUMP_V_C + swept


def _pump_chamber(o, d, p_tank_gauge, backend):
    # compressing: P0 (V_max / V(d))^n until it reaches P0 + p_tank + dP_c, then the valve is open
    closed = PUMP_P0 * o.pow(PUMP_V_MAX / pump_volume(d, backend=backend), PUMP_N)
    opened = PUMP_P0 + p_tank_gauge + PUMP_DP_C
    is_open = closed >= opened
    return o.if_else(is_open, opened, closed), is_open


def pump_force(d, d_dot, p_tank_gauge, *, width=SPEED_WIDTH, backend="math"):
    """Pump force on the leg, compressive positive, N (PumpModel::force).

    v = -d_dot; friction = F_c sgn(v) + c_v v with sgn(v) = tanh(v / width)
    (width in m/s; 0: the exact sign). Compressing or at rest (d_dot <= 0):
    F = (P_c(d) - P0) A(d) + friction, P_c = min(P0 (V_max / V(d))^n, P0 + p_tank_gauge + dP_c).
    Extending (d_dot > 0): friction only.
    d m, d_dot m/s, p_tank_gauge Pa gauge.
    """
    o = _ops(backend)
    v = -d_dot
    friction = PUMP_F_C * _sgn(o, v, width) + PUMP_C_V * v
    pc, _ = _pump_chamber(o, d, p_tank_gauge, backend)
    gas = (pc - PUMP_P0) * pump_area(d, backend=backend) + friction
    return o.if_else(d_dot > 0.0, friction, gas)


def pump_dforce_dd(d, d_dot, p_tank_gauge, *, backend="math"):
    """dF_pump/dd at fixed d_dot and tank pressure, N/m (PumpModel::dforce_dd).

    Valve closed: dP_c/dd A + (P_c - P0) dA/dd with dP_c/dd = -n P_c A / V;
    valve open: (P_c - P0) dA/dd; extending: 0.
    """
    o = _ops(backend)
    pc, is_open = _pump_chamber(o, d, p_tank_gauge, backend)
    area = pump_area(d, backend=backend)
    dp = o.if_else(is_open, 0.0, -PUMP_N * pc * area / pump_volume(d, backend=backend))
    slope = dp * area + (pc - PUMP_P0) * pump_darea_dd(d, backend=backend)
    return o.if_else(d_dot > 0.0, 0.0, slope)
