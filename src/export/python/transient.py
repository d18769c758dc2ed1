# --- valve transient (PHYSICS.md section 5, the paper's eqs. 7-8) -----------


def transient_omega(p_t0_gauge, *, backend="math"):
    """omega_n at a tank pressure, rad/s: omega_n,ref (p_t0_gauge / P_ref)^beta
    (pressure-dependence; omega_n,ref itself when beta = 0)."""
    if TRANSIENT_BETA == 0.0:
        return TRANSIENT_OMEGA_N
    o = _ops(backend)
    return TRANSIENT_OMEGA_N * o.pow(p_t0_gauge / TRANSIENT_P_REF, TRANSIENT_BETA)


def transient_valve(t, t_open, *, width_t=0.0, backend="math"):
    """The delayed valve step s_v(t - tau_d) for a command at t_open (s): 1 from
    t_open + tau_d on, else 0; width_t > 0 (s) smooths it as (1 + tanh((t - t_s) / width_t)) / 2."""
    o = _ops(backend)
    late = t - (t_open + TRANSIENT_TAU_D)
    if width_t == 0:
        return o.if_else(late >= 0.0, 1.0, 0.0)
    return 0.5 * (1.0 + o.tanh(late / width_t))


def transient_rhs(x, u, p_t0_gauge, *, backend="math"):
    """x' = A(p) x + B(p) u, the transient as a first-order system (TransientModel::state_space).

    k1 delta'' + k2 delta' + k3 delta = u, i.e. with omega = transient_omega(p):
    delta'' = -omega^2 delta - 2 zeta omega delta' + (omega^2 / k3) u, states
    x = [delta, delta'] and, with line-resonance, the load cell's filtered m = H delta:
    m'' = w_r^2 (delta - m) - 2 zeta_r w_r m', x = [delta, delta', m, m'].
    u is the valve input already delayed by tau_d (transient_valve). Returns a list.
    """
    o = _ops(backend)
    w = transient_omega(p_t0_gauge, backend=backend)
    out = [x[1], (-w * w) * x[0] + (-2.0 * TRANSIENT_ZETA * w) * x[1] + (w * w / TRANSIENT_K3) * u]
    if TRANSIENT_NX == 4:
        wr = 2.0 * math.pi * TRANSIENT_F_R
        out += [x[3], (wr * wr) * x[0] + (-wr * wr) * x[2] + (-2.0 * TRANSIENT_ZETA_R * wr) * x[3]]
    return out


def transient_rhs_t(t, x, t_open, p_t0_gauge, *, width_t=0.0, backend="math"):
    """x'(t) for a valve command at t_open: transient_rhs(x, transient_valve(t, t_open), p)."""
    u = transient_valve(t, t_open, width_t=width_t, backend=backend)
    return transient_rhs(x, u, p_t0_gauge, backend=backend)


def transient_output(x):
    """delta as the actuator force sees it: x[0], or the filtered x[2] with line-resonance."""
    return x[TRANSIENT_OUTPUT]


def _mat_mul(a, b):
    n = len(a)
    return [[sum(a[i][k] * b[k][j] for k in range(n)) for j in range(n)] for i in range(n)]


def _expm(m):
    # scaling and squaring with an 18-term Taylor series, as sysid's Mat::expm
    n = len(m)
    norm = max(sum(abs(v) for v in row) for row in m)
    s = int(math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scale = 0.5 ** s
    x = [[v * scale for v in row] for row in m]
    term = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    total = [row[:] for row in term]
    for k in range(1, 19):
        term = [[v / k for v in row] for row in _mat_mul(term, x)]
        total = [[a + b for a, b in zip(ra, rb)] for ra, rb in zip(total, term)]
    for _ in range(s):
        total = _mat_mul(total, total)
    return total


def _step_response(t_since_open, p_t0_gauge):
    h = t_since_open - TRANSIENT_TAU_D
    if not h >= 0.0:
        return 0.0
    w = transient_omega(p_t0_gauge)
    n = TRANSIENT_NX
    a = [[0.0] * n for _ in range(n)]
    a[0][1] = 1.0
    a[1][0] = -w * w
    a[1][1] = -2.0 * TRANSIENT_ZETA * w
    b = [0.0, w * w / TRANSIENT_K3] + [0.0] * (n - 2)
    if n == 4:
        wr = 2.0 * math.pi * TRANSIENT_F_R
        a[2][3] = 1.0
        a[3][0] = wr * wr
        a[3][2] = -wr * wr
        a[3][3] = -2.0 * TRANSIENT_ZETA_R * wr
    m = [[a[i][j] * h for j in range(n)] + [b[i] * h] for i in range(n)] + [[0.0] * (n + 1)]
    return _expm(m)[TRANSIENT_OUTPUT][n]


def transient_delta(t_since_open, p_t0_gauge, *, backend="math"):
    """delta(t) after a valve step at t = 0, exactly (TransientModel::response): 0 before
    tau_d, then Gamma(t - tau_d)[out] = (int_0^(t - tau_d) e^(A s) ds B)[out].
    Numbers only (math, numpy elementwise); in CasADi integrate transient_rhs instead."""
    if backend == "math":
        return _step_response(t_since_open, p_t0_gauge)
    if backend == "numpy":
        np = _ops(backend).np
        return np.vectorize(_step_response, otypes=[float])(t_since_open, p_t0_gauge)
    raise TypeError("transient_delta evaluates numbers (backend 'math' or 'numpy'); "
                    "in CasADi make delta a state and integrate transient_rhs")
