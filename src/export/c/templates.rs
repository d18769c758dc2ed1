//! The C99 text of the exports. `$REAL`, `$STEM` and `$UP` are the model's real type,
//! file stem and upper-case prefix; `L_` and the `*_` math macros come from the prelude.

pub const PUMP_DOC: &str =
    "Pump force on the leg, compressive positive (PumpModel::force, dforce_dd).
Quasi-static, SI: d m, d_dot m/s (negative while compressing), p_tank_gauge Pa gauge,
force N, dF/dd N/m. Compression (d_dot < 0): the chamber holds the air drawn in at the
top of the stroke until it reaches the tank pressure plus cracking, then the valve is
open. Extension (d_dot > 0): friction only. At rest (d_dot = 0): gas force, no friction.";

pub const PUMP_H: &str = "\
/** F_pump(d, d_dot, p_tank_gauge), N */
$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge);
/** dF_pump/dd at fixed d_dot and tank pressure, N/m */
$REAL $STEM_dforce_dd($REAL d, $REAL d_dot, $REAL p_tank_gauge);
";

pub const PUMP_BOYLE_C: &str = "\
static $REAL area($REAL d)
{
    if (d <= L2) return A2;
    if (d > L1) return A1;
    return A2 + (A1 - A2) * (d - L2) / (L1 - L2);
}

static $REAL darea_dd($REAL d)
{
    if (d <= L2 || d > L1) return L_(0.0);
    return (A1 - A2) / (L1 - L2);
}

static $REAL volume($REAL d)
{
    $REAL s;
    if (d <= L2) {
        s = A2 * d;
    } else if (d <= L1) {
        const $REAL x = d - L2;
        s = A2 * d + L_(0.5) * (A1 - A2) * x * x / (L1 - L2);
    } else {
        const $REAL v1 = A2 * L1 + L_(0.5) * (A1 - A2) * (L1 - L2);
        s = v1 + A1 * (d - L1);
    }
    return V_C + s;
}

/* absolute chamber pressure compressing at d; *open tells whether the valve is open */
static $REAL chamber($REAL d, $REAL p_tank_gauge, int *open)
{
    const $REAL closed = P0 * POW_(V_MAX / volume(d), N_POLY);
    const $REAL opened = P0 + p_tank_gauge + DP_C;
    *open = closed >= opened;
    return *open ? opened : closed;
}

$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge)
{
    const $REAL v = -d_dot;
    const $REAL sgn = v > L_(0.0) ? L_(1.0) : (v < L_(0.0) ? -L_(1.0) : L_(0.0));
    const $REAL friction = F_C * sgn + C_V * v;
    int open;
    $REAL pc;
    if (d_dot > L_(0.0)) return friction;
    pc = chamber(d, p_tank_gauge, &open);
    return (pc - P0) * area(d) + friction;
}

$REAL $STEM_dforce_dd($REAL d, $REAL d_dot, $REAL p_tank_gauge)
{
    int open;
    $REAL pc, dp;
    if (d_dot > L_(0.0)) return L_(0.0);
    pc = chamber(d, p_tank_gauge, &open);
    dp = open ? L_(0.0) : -N_POLY * pc * area(d) / volume(d);
    return dp * area(d) + (pc - P0) * darea_dd(d);
}
";

pub const PUMP_STAGEWISE_DOC: &str =
    "Pump force on the leg, compressive positive: the paper's stage-wise model (eq. 4).
SI: d m, d_dot m/s (negative while compressing), p_tank_gauge Pa gauge, force N,
dF/dd N/m. Closed valve: m1 d + b1 (d > l1), m2 d + b2 (l2 < d <= l1),
c1 d^2 + c2 d + c3 (d <= l2); below the knee d_C (F_closed(d_C) = p A(d_C)) the force is
F_closed(d_C) (c4 d^2 + c5 d + c6); extending: F_ext.
The knee search costs up to 2060 evaluations of F_closed: call sysid_pump_knee once per
stroke (the tank pressure barely moves within one) and sysid_pump_force_knee per sample.";

pub const PUMP_STAGEWISE_H: &str = "\
/** F_pump(d, d_dot, p_tank_gauge), N (searches the knee on every call) */
$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge);
/** dF_pump/dd at fixed d_dot and tank pressure, N/m */
$REAL $STEM_dforce_dd($REAL d, $REAL d_dot, $REAL p_tank_gauge);
/** the knee d_C (m) at a tank pressure (Pa gauge): 1 and *d_c set, or 0 when the valve stays closed */
int $STEM_knee($REAL p_tank_gauge, $REAL *d_c);
/** F_pump with a knee from $STEM_knee (has_knee its return value) */
$REAL $STEM_force_knee($REAL d, $REAL d_dot, int has_knee, $REAL d_c);
/** dF_pump/dd with a knee from $STEM_knee */
$REAL $STEM_dforce_dd_knee($REAL d, $REAL d_dot, int has_knee, $REAL d_c);
";

pub const PUMP_STAGEWISE_C: &str = "\
static $REAL area($REAL d)
{
    if (d <= L2) return A2;
    if (d > L1) return A1;
    return A2 + (A1 - A2) * (d - L2) / (L1 - L2);
}

static $REAL f_closed($REAL d)
{
    if (d > L1) return M1 * d + B1;
    if (d > L2) return M2 * d + B2;
    return (C1 * d + C2) * d + C3;
}

static $REAL df_closed($REAL d)
{
    if (d > L1) return M1;
    if (d > L2) return M2;
    return L_(2.0) * C1 * d + C2;
}

static $REAL shape($REAL d)
{
    return (C4 * d + C5) * d + C6;
}

static $REAL knee_g($REAL d, $REAL p)
{
    return f_closed(d) - p * area(d);
}

int $STEM_knee($REAL p_tank_gauge, $REAL *d_c)
{
    const int steps = 2000;
    const $REAL h = (D_MAX - D_MIN) / ($REAL)steps;
    $REAL hi = D_MAX;
    int k, i;
    if (knee_g(D_MAX, p_tank_gauge) >= L_(0.0)) {
        *d_c = D_MAX;
        return 1;
    }
    for (k = 1; k <= steps; k++) {
        const $REAL lo = D_MAX - h * ($REAL)k;
        if (knee_g(lo, p_tank_gauge) >= L_(0.0)) {
            /* bisect on [lo, hi]: g(lo) >= 0 > g(hi) */
            $REAL a = lo, b = hi;
            for (i = 0; i < 60; i++) {
                const $REAL m = L_(0.5) * (a + b);
                if (knee_g(m, p_tank_gauge) >= L_(0.0)) {
                    a = m;
                } else {
                    b = m;
                }
            }
            *d_c = L_(0.5) * (a + b);
            return 1;
        }
        hi = lo;
    }
    return 0;
}

$REAL $STEM_force_knee($REAL d, $REAL d_dot, int has_knee, $REAL d_c)
{
    if (d_dot > L_(0.0)) return F_EXT;
    if (has_knee && d < d_c) return f_closed(d_c) * shape(d);
    return f_closed(d);
}

$REAL $STEM_dforce_dd_knee($REAL d, $REAL d_dot, int has_knee, $REAL d_c)
{
    if (d_dot > L_(0.0)) return L_(0.0);
    if (has_knee && d < d_c) return f_closed(d_c) * (L_(2.0) * C4 * d + C5);
    return df_closed(d);
}

$REAL $STEM_force($REAL d, $REAL d_dot, $REAL p_tank_gauge)
{
    $REAL d_c = L_(0.0);
    int has_knee;
    if (d_dot > L_(0.0)) return F_EXT;
    has_knee = $STEM_knee(p_tank_gauge, &d_c);
    return $STEM_force_knee(d, d_dot, has_knee, d_c);
}

$REAL $STEM_dforce_dd($REAL d, $REAL d_dot, $REAL p_tank_gauge)
{
    $REAL d_c = L_(0.0);
    int has_knee;
    if (d_dot > L_(0.0)) return L_(0.0);
    has_knee = $STEM_knee(p_tank_gauge, &d_c);
    return $STEM_dforce_dd_knee(d, d_dot, has_knee, d_c);
}
";

pub const ACTUATOR_DOC: &str =
    "Quasi-static actuator force, pushing positive (ActuatorModel::force_static_at,
dforce_dd_at; the paper's eq. 6 with dead volume and polytropic index):
F_static(d) = A_pa (P_eq ((V_t + V_d) / (V_t + V_d + A_pa d))^n - P0),
P_eq = (P_t0 V_t + P0 V_d) / (V_t + V_d), P_t0 = P0 + p_t0_gauge (the tank before the
valve opens). SI: d m, p_t0_gauge Pa gauge, force N, dF/dd N/m. Friction and leak are
not part of the quasi-static force (see the model file's F_c, c_v, tau, tau_a).";

pub const ACTUATOR_H: &str = "\
/** F_static(d, p_t0_gauge), N */
$REAL $STEM_force_static($REAL d, $REAL p_t0_gauge);
/** dF_static/dd, N/m: -n A_pa^2 P(d) / V(d) */
$REAL $STEM_dforce_dd($REAL d, $REAL p_t0_gauge);
";

pub const ACTUATOR_C: &str = "\
static $REAL volume($REAL d)
{
    return V_T + V_D + AREA * d;
}

static $REAL pressure_static($REAL d, $REAL p_t0)
{
    const $REAL p_eq = (p_t0 * V_T + P0 * V_D) / (V_T + V_D);
    return p_eq * POW_((V_T + V_D) / volume(d), N_POLY);
}

$REAL $STEM_force_static($REAL d, $REAL p_t0_gauge)
{
    return AREA * (pressure_static(d, P0 + p_t0_gauge) - P0);
}

$REAL $STEM_dforce_dd($REAL d, $REAL p_t0_gauge)
{
    const $REAL p = pressure_static(d, P0 + p_t0_gauge);
    return -N_POLY * AREA * AREA * p / volume(d);
}
";

pub const TRANSIENT_DOC: &str =
    "Valve-step transient delta(t) (the paper's eqs. 7-8: k1 delta'' + k2 delta' + k3 delta = s_v),
stepped at a fixed sample time dt; the actuator force is F_pa = F_static(d) delta.
With line-resonance the output is the filtered H(s) delta the load cell sees.
Usage: sysid_transient_state s; sysid_transient_init(&s, p_t0_gauge, dt); then once per
sample delta = sysid_transient_step(&s, valve) with valve 0 (closed) or 1 (open) held
over the coming sample: it returns delta at the end of that sample. The valve delay
tau_d is applied inside (a buffer of past inputs, fractional delays exact); init
computes the exact zero-order-hold discretisation e^{A dt} by scaling and squaring, at
the given tank pressure (Pa gauge; omega_n depends on it with pressure-dependence).
init returns 0, or SYSID_TRANSIENT_EDT (dt not positive), SYSID_TRANSIENT_EDELAY (tau_d
longer than the delay buffer at this dt: define SYSID_TRANSIENT_DELAY_CAPACITY larger,
the same in every file that includes this header), SYSID_TRANSIENT_EPRESSURE (no finite
model at this pressure).";

pub const TRANSIENT_H: &str = "\
/** init: dt not positive */
#define $UP_EDT (-1)
/** init: the valve delay needs more than $UP_DELAY_CAPACITY - 2 samples */
#define $UP_EDELAY (-2)
/** init: the model is not finite at this tank pressure */
#define $UP_EPRESSURE (-3)

/** the evaluator's state; fill with $STEM_init */
typedef struct {
    /** e^{A dt} - I (x[k+1] = x[k] + (e^{A dt} - I) x[k] + ..., which keeps float accurate) */
    $REAL phi_minus_i[$UP_NX][$UP_NX];
    /** input response to u[k - delay], held over the end of the interval */
    $REAL gamma_now[$UP_NX];
    /** input response to u[k - delay - 1], held over its start */
    $REAL gamma_prev[$UP_NX];
    /** the state: delta, delta' (then the line filter's two) */
    $REAL x[$UP_NX];
    /** past inputs, a ring buffer */
    $REAL past[$UP_DELAY_CAPACITY];
    /** whole samples of delay */
    int delay;
    /** where the next input goes in past */
    int head;
} $STEM_state;

/** at rest, valve closed, for a tank at p_t0_gauge (Pa gauge) and sample time dt (s); 0 when fine */
int $STEM_init($STEM_state *s, $REAL p_t0_gauge, $REAL dt);
/** hold valve_input (0 or 1) over one sample; returns delta at its end */
$REAL $STEM_step($STEM_state *s, $REAL valve_input);
/** the current delta */
$REAL $STEM_delta(const $STEM_state *s);
/** back to rest, valve closed, same pressure and dt */
void $STEM_reset($STEM_state *s);
";

pub const TRANSIENT_C: &str = "\
#define NX_ $UP_NX
#define NA_ (NX_ + 1)
#define CAP_ $UP_DELAY_CAPACITY
#define PI_ L_(3.14159265358979323846)

/* omega_n at a tank pressure, as TransientModel::omega_at */
static $REAL omega_at($REAL p_t0_gauge)
{
    if (BETA == L_(0.0)) return OMEGA_N;
    return OMEGA_N * POW_(p_t0_gauge / P_REF, BETA);
}

/* x' = A x + B u, as TransientModel::state_space */
static void state_space($REAL p_t0_gauge, $REAL a[NX_][NX_], $REAL b[NX_])
{
    const $REAL w = omega_at(p_t0_gauge);
    int i, j;
    for (i = 0; i < NX_; i++) {
        for (j = 0; j < NX_; j++) a[i][j] = L_(0.0);
        b[i] = L_(0.0);
    }
    a[0][1] = L_(1.0);
    a[1][0] = -w * w;
    a[1][1] = -L_(2.0) * ZETA * w;
    b[1] = w * w / K3;
#if HAS_LINE_
    {
        const $REAL wr = L_(2.0) * PI_ * F_R;
        a[2][3] = L_(1.0);
        a[3][0] = wr * wr;
        a[3][2] = -wr * wr;
        a[3][3] = -L_(2.0) * ZETA_R * wr;
    }
#endif
}

static void mul_(const $REAL x[NA_][NA_], const $REAL y[NA_][NA_], $REAL out[NA_][NA_])
{
    int i, j, k;
    for (i = 0; i < NA_; i++) {
        for (j = 0; j < NA_; j++) {
            $REAL acc = L_(0.0);
            for (k = 0; k < NA_; k++) acc += x[i][k] * y[k][j];
            out[i][j] = acc;
        }
    }
}

/* m = e^m - I, scaling and squaring with an 18-term Taylor series, as Mat::expm; kept
 * without the identity (squaring as E <- 2 E + E E) so that float keeps the digits of
 * e^{A dt} that differ from I when dt is small */
static void expm_minus_i_($REAL m[NA_][NA_])
{
    $REAL x[NA_][NA_], term[NA_][NA_], sum[NA_][NA_], tmp[NA_][NA_];
    $REAL norm = L_(0.0), scale;
    int i, j, k, s = 0;
    for (i = 0; i < NA_; i++) {
        $REAL row = L_(0.0);
        for (j = 0; j < NA_; j++) row += FABS_(m[i][j]);
        if (row > norm) norm = row;
    }
    /* s = ceil(log2(norm / 0.5)) halvings, exact in binary floating point */
    scale = L_(1.0);
    while (norm * scale > L_(0.5) && s < 200) {
        scale *= L_(0.5);
        s++;
    }
    for (i = 0; i < NA_; i++) {
        for (j = 0; j < NA_; j++) {
            x[i][j] = m[i][j] * scale;
            term[i][j] = i == j ? L_(1.0) : L_(0.0);
            sum[i][j] = L_(0.0);
        }
    }
    for (k = 1; k <= 18; k++) {
        mul_((const $REAL (*)[NA_])term, (const $REAL (*)[NA_])x, tmp);
        for (i = 0; i < NA_; i++) {
            for (j = 0; j < NA_; j++) {
                term[i][j] = tmp[i][j] / ($REAL)k;
                sum[i][j] += term[i][j];
            }
        }
    }
    for (k = 0; k < s; k++) {
        mul_((const $REAL (*)[NA_])sum, (const $REAL (*)[NA_])sum, tmp);
        for (i = 0; i < NA_; i++) {
            for (j = 0; j < NA_; j++) sum[i][j] = L_(2.0) * sum[i][j] + tmp[i][j];
        }
    }
    for (i = 0; i < NA_; i++) {
        for (j = 0; j < NA_; j++) m[i][j] = sum[i][j];
    }
}

/* Phi - I = e^{A h} - I, Gamma = int_0^h e^{A s} ds B, from e^{[[A, B], [0, 0]] h} (as discretise) */
static void discretise($REAL a[NX_][NX_], $REAL b[NX_], $REAL h, $REAL phi_i[NX_][NX_], $REAL gamma[NX_])
{
    $REAL m[NA_][NA_];
    int i, j;
    for (i = 0; i < NA_; i++) {
        for (j = 0; j < NA_; j++) m[i][j] = L_(0.0);
    }
    for (i = 0; i < NX_; i++) {
        for (j = 0; j < NX_; j++) m[i][j] = a[i][j] * h;
        m[i][NX_] = b[i] * h;
    }
    expm_minus_i_(m);
    for (i = 0; i < NX_; i++) {
        for (j = 0; j < NX_; j++) phi_i[i][j] = m[i][j];
        gamma[i] = m[i][NX_];
    }
}

void $STEM_reset($STEM_state *s)
{
    int i;
    for (i = 0; i < NX_; i++) s->x[i] = L_(0.0);
    for (i = 0; i < CAP_; i++) s->past[i] = L_(0.0);
    s->head = 0;
}

int $STEM_init($STEM_state *s, $REAL p_t0_gauge, $REAL dt)
{
    $REAL a[NX_][NX_], b[NX_], delay, frac;
    const $REAL w = omega_at(p_t0_gauge);
    long whole;
    int i, j;
    if (!(dt > L_(0.0))) return $UP_EDT;
    if (!(w > L_(0.0)) || !isfinite(w)) return $UP_EPRESSURE;
    delay = TAU_D / dt;
    if (!(delay < ($REAL)CAP_)) return $UP_EDELAY;
    whole = (long)FLOOR_(delay);
    frac = delay - ($REAL)whole;
    /* a delay within 1e-6 samples of a whole number is that number */
    if (frac > L_(1.0) - L_(1e-6)) {
        whole += 1;
        frac = L_(0.0);
    } else if (frac < L_(1e-6)) {
        frac = L_(0.0);
    }
    if (whole + 2 > CAP_) return $UP_EDELAY;
    state_space(p_t0_gauge, a, b);
    discretise(a, b, dt, s->phi_minus_i, s->gamma_now);
    for (i = 0; i < NX_; i++) s->gamma_prev[i] = L_(0.0);
    if (frac > L_(0.0)) {
        $REAL late_i[NX_][NX_], early_i[NX_][NX_], g_early[NX_];
        discretise(a, b, (L_(1.0) - frac) * dt, late_i, s->gamma_now);
        discretise(a, b, frac * dt, early_i, g_early);
        for (i = 0; i < NX_; i++) {
            s->gamma_prev[i] = g_early[i];
            for (j = 0; j < NX_; j++) s->gamma_prev[i] += late_i[i][j] * g_early[j];
        }
    }
    s->delay = (int)whole;
    for (i = 0; i < NX_; i++) {
        for (j = 0; j < NX_; j++) {
            if (!isfinite(s->phi_minus_i[i][j])) return $UP_EPRESSURE;
        }
        if (!isfinite(s->gamma_now[i]) || !isfinite(s->gamma_prev[i])) return $UP_EPRESSURE;
    }
    $STEM_reset(s);
    return 0;
}

$REAL $STEM_step($STEM_state *s, $REAL valve_input)
{
    $REAL xn[NX_], u_now, u_prev;
    int i, j, at;
    s->past[s->head] = valve_input;
    at = s->head - s->delay;
    if (at < 0) at += CAP_;
    u_now = s->past[at];
    u_prev = s->past[at == 0 ? CAP_ - 1 : at - 1];
    for (i = 0; i < NX_; i++) {
        $REAL acc = L_(0.0);
        for (j = 0; j < NX_; j++) acc += s->phi_minus_i[i][j] * s->x[j];
        xn[i] = s->x[i] + (acc + s->gamma_now[i] * u_now + s->gamma_prev[i] * u_prev);
    }
    for (i = 0; i < NX_; i++) s->x[i] = xn[i];
    s->head = s->head + 1 == CAP_ ? 0 : s->head + 1;
    return s->x[OUT_];
}

$REAL $STEM_delta(const $STEM_state *s)
{
    return s->x[OUT_];
}
";
