//! The MATLAB export: a function file per model, `sysid_<kind>.m`, that returns a struct
//! with the parameters (SI) and evaluation handles, for Simulink (a MATLAB Function block
//! or the state-space matrices) and MATLAB optimisers. The handles take scalars or
//! arrays of one size (scalars expand) and evaluate the same formulas and branches as
//! the library and the C export:
//! - pump: `m.force(d, d_dot, p_tank_gauge)`, `m.dforce_dd(...)`; stagewise also
//!   `m.knee(p_tank_gauge)` (NaN when the valve stays closed);
//! - actuator: `m.force_static(d, p_t0_gauge)`, `m.dforce_dd(d, p_t0_gauge)`;
//! - transient: `m.state_space(p)` -> `[A, B, C]`, `m.discretise(p, dt)` -> `[Phi, Gamma]`,
//!   `m.response(t, t_c, p)` (as [`TransientModel::response`], valve delay included),
//!   `s = m.init(p, dt)` and `[delta, s] = m.step(s, u)` (as the C evaluator); with user
//!   effects also `m.force(delta, f_scale, p, ...)`, `F_scale delta + T`
//!   ([`super::user_transient`]).
//!
//! [`TransientModel::response`]: crate::model::transient::TransientModel::response

use super::{num, provenance, Evaluator, Source};
use crate::model::actuator::ActuatorModel;
use crate::model::pump::{BoyleParams, PumpModel};
use crate::model::transient::TransientModel;
use crate::Result;

/// Render one model's function file: `(file name, text)`.
pub fn render(s: &Source) -> Result<(String, String)> {
    let stem = s.stem();
    let f = &s.file;
    let (params, handles, body, usage) = parts(&s.model);
    let (params, handles, body, usage) = if s.user.is_empty() {
        let params = params
            .into_iter()
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        (
            params,
            handles.to_string(),
            body.to_string(),
            usage.to_string(),
        )
    } else if let Evaluator::Transient(_) = &s.model {
        super::user_transient::matlab_model(s, params, handles, body, usage)?
    } else {
        super::user_script::matlab_model(s, params, handles, body, usage)?
    };
    let mut out = format!(
        "function m = {stem}()\n%{} {} model exported by sysid.\n",
        stem.to_ascii_uppercase(),
        f.kind.name()
    );
    for line in provenance(s) {
        out += &format!("%   {}\n", line.trim_end());
    }
    out += &format!("%\n%   m = {stem}() returns the parameters (SI: m, m/s, Pa gauge, N, s) in m.params\n%   and these handles (scalars or arrays of one size):\n");
    for h in usage.lines() {
        out += &format!("%     {}\n", h.trim());
    }
    out += "\nP = struct();\n";
    for (name, v) in &params {
        out += &format!("P.{name} = {};\n", num(*v)?);
    }
    let effects: Vec<String> = f
        .effects
        .iter()
        .map(|e| format!("'{}'", e.name()))
        .collect();
    out += &format!(
        "m = struct();\nm.kind = '{}';\nm.model = '{}';\nm.version = {};\nm.source = '{}';\nm.effects = {{{}}};\nm.params = P;\n{handles}end\n\n",
        f.kind.name(),
        super::user::comment_safe(&f.model).replace('\'', "''"),
        f.version,
        super::user::comment_safe(&s.path).replace('\'', "''"),
        effects.join(", ")
    );
    out += EACH_M;
    out += &body;
    Ok((format!("{stem}.m"), out))
}

/// The parts of a model's MATLAB file: its parameters, the handles `m` holds, the local
/// functions they call, and the usage lines of the help text.
type Parts = (
    Vec<(&'static str, f64)>,
    &'static str,
    &'static str,
    &'static str,
);

/// [`Parts`] of each kind of model.
fn parts(model: &Evaluator) -> Parts {
    match model {
        Evaluator::Pump(PumpModel::Boyle { params: p, d_max }) => {
            // every field named: a new parameter of the model is exported here or left out
            // on purpose (the tank pressure is the code's input: its volume and leak are not)
            let BoyleParams {
                p0,
                v_t: _,
                geometry: g,
                f_c,
                c_v,
                dp_c,
                n,
                leak_rate: _,
            } = p;
            (
            vec![
                ("p0", *p0),
                ("a1", g.a1),
                ("a2", g.a2),
                ("l2", g.l2),
                ("l1", g.l1),
                ("v_c", g.v_c),
                ("f_c", *f_c),
                ("c_v", *c_v),
                ("dp_c", *dp_c),
                ("n", *n),
                ("d_max", *d_max),
                ("v_max", g.volume(*d_max)),
            ],
            "m.force = @(d, d_dot, p) each_(@(a, b, c) boyle_force_(P, a, b, c), d, d_dot, p);\n\
             m.dforce_dd = @(d, d_dot, p) each_(@(a, b, c) boyle_dforce_(P, a, b, c), d, d_dot, p);\n",
            BOYLE_M,
            "F = m.force(d, d_dot, p_tank_gauge)   pump force, compressive positive, N\n\
             g = m.dforce_dd(d, d_dot, p_tank_gauge)   dF/dd, N/m",
        )
        }
        Evaluator::Pump(PumpModel::Stagewise(w)) => {
            let mut v = vec![("l2", w.l2), ("l1", w.l1)];
            for (name, x) in ["m1", "b1", "m2", "b2", "c1", "c2", "c3"]
                .into_iter()
                .zip(w.closed)
            {
                v.push((name, x));
            }
            for (name, x) in ["c4", "c5", "c6"].into_iter().zip(w.open) {
                v.push((name, x));
            }
            v.extend([
                ("f_ext", w.f_ext),
                ("a1", w.geometry.a1),
                ("a2", w.geometry.a2),
                ("d_max", w.d_max),
                ("d_min", w.d_min),
            ]);
            (
                v,
                "m.force = @(d, d_dot, p) each_(@(a, b, c) sw_force_(P, a, b, c), d, d_dot, p);\n\
             m.dforce_dd = @(d, d_dot, p) each_(@(a, b, c) sw_dforce_(P, a, b, c), d, d_dot, p);\n\
             m.knee = @(p) each_(@(a) sw_knee_(P, a), p);\n",
                STAGEWISE_M,
                "F = m.force(d, d_dot, p_tank_gauge)   pump force, compressive positive, N\n\
             g = m.dforce_dd(d, d_dot, p_tank_gauge)   dF/dd, N/m\n\
             d_c = m.knee(p_tank_gauge)   where the valve opens, m (NaN: never)",
            )
        }
        Evaluator::Actuator(a) => {
            // every field named: a new parameter is exported here or left out on purpose
            // (the leaks act over time, which the static force leaves out)
            let ActuatorModel {
                v_t,
                area,
                v_d,
                n,
                p0,
                f_c,
                c_v,
                tau: _,
                tau_a: _,
                p_t0_gauge,
                effects: _,
            } = a;
            (
                vec![
                    ("v_t", *v_t),
                    ("v_d", *v_d),
                    ("area", *area),
                    ("n", *n),
                    ("p0", *p0),
                    ("f_c", *f_c),
                    ("c_v", *c_v),
                    ("p_t0_gauge", *p_t0_gauge),
                ],
                "m.force_static = @(d, p) each_(@(a, b) act_force_(P, a, b), d, p);\n\
         m.dforce_dd = @(d, p) each_(@(a, b) act_dforce_(P, a, b), d, p);\n",
                ACTUATOR_M,
                "F = m.force_static(d, p_t0_gauge)   quasi-static actuator force, N\n\
         g = m.dforce_dd(d, p_t0_gauge)   dF_static/dd, N/m",
            )
        }
        Evaluator::Transient(t) => {
            // every field named: a new parameter is exported here or left out on purpose
            let TransientModel {
                omega_n,
                zeta,
                k3,
                tau_d,
                beta,
                line,
                effects: _,
            } = t;
            let (f_r, zeta_r) = line.unwrap_or((0.0, 0.0));
            (
            vec![
                ("omega_n", *omega_n),
                ("zeta", *zeta),
                ("k3", *k3),
                ("tau_d", *tau_d),
                ("beta", *beta),
                ("p_ref", crate::model::transient::P_REF),
                ("line", f64::from(u8::from(line.is_some()))),
                ("f_r", f_r),
                ("zeta_r", zeta_r),
            ],
            "m.state_space = @(p) tr_ss_(P, p);\n\
             m.discretise = @(p, dt) tr_disc_(P, p, dt);\n\
             m.response = @(t, t_c, p) tr_response_(P, t, t_c, p);\n\
             m.init = @(p, dt) tr_init_(P, p, dt);\n\
             m.step = @(s, u) tr_step_(s, u);\n",
            TRANSIENT_M,
            "[A, B, C] = m.state_space(p_t0_gauge)   x' = A x + B u, delta = C x\n\
             [Phi, Gamma] = m.discretise(p_t0_gauge, dt)   exact zero-order hold (no delay)\n\
             delta = m.response(t, t_c, p_t0_gauge)   valve step at t_c, delay included\n\
             s = m.init(p_t0_gauge, dt); [delta, s] = m.step(s, u)   u held one sample, delay included",
        )
        }
    }
}

const EACH_M: &str = "\
function y = each_(f, varargin)
% apply the scalar f elementwise; scalar arguments expand
sz = [1 1];
for k = 1:numel(varargin)
  if ~isscalar(varargin{k}), sz = size(varargin{k}); end
end
for k = 1:numel(varargin)
  if isscalar(varargin{k}), varargin{k} = repmat(varargin{k}, sz); end
  if ~isequal(size(varargin{k}), sz)
    error('sysid:size', 'the arguments must be scalars or arrays of one size');
  end
end
y = zeros(sz);
args = cell(1, numel(varargin));
for i = 1:numel(y)
  for k = 1:numel(varargin), args{k} = varargin{k}(i); end
  y(i) = f(args{:});
end
end
";

const BOYLE_M: &str = "
function a = area_(P, d)
if d <= P.l2, a = P.a2; elseif d > P.l1, a = P.a1;
else, a = P.a2 + (P.a1 - P.a2) * (d - P.l2) / (P.l1 - P.l2); end
end

function g = darea_(P, d)
if d <= P.l2 || d > P.l1, g = 0; else, g = (P.a1 - P.a2) / (P.l1 - P.l2); end
end

function v = volume_(P, d)
if d <= P.l2
  s = P.a2 * d;
elseif d <= P.l1
  x = d - P.l2;
  s = P.a2 * d + 0.5 * (P.a1 - P.a2) * x * x / (P.l1 - P.l2);
else
  s = P.a2 * P.l1 + 0.5 * (P.a1 - P.a2) * (P.l1 - P.l2) + P.a1 * (d - P.l1);
end
v = P.v_c + s;
end

function [pc, open] = chamber_(P, d, p)
closed = P.p0 * (P.v_max / volume_(P, d))^P.n;
opened = P.p0 + p + P.dp_c;
open = closed >= opened;
if open, pc = opened; else, pc = closed; end
end

function F = boyle_force_(P, d, d_dot, p)
v = -d_dot;
F = P.f_c * sign(v) + P.c_v * v;
if d_dot > 0, return; end
pc = chamber_(P, d, p);
F = (pc - P.p0) * area_(P, d) + F;
end

function g = boyle_dforce_(P, d, d_dot, p)
g = 0;
if d_dot > 0, return; end
[pc, open] = chamber_(P, d, p);
if open, dp = 0; else, dp = -P.n * pc * area_(P, d) / volume_(P, d); end
g = dp * area_(P, d) + (pc - P.p0) * darea_(P, d);
end
";

const STAGEWISE_M: &str = "
function a = area_(P, d)
if d <= P.l2, a = P.a2; elseif d > P.l1, a = P.a1;
else, a = P.a2 + (P.a1 - P.a2) * (d - P.l2) / (P.l1 - P.l2); end
end

function f = closed_(P, d)
if d > P.l1, f = P.m1 * d + P.b1; elseif d > P.l2, f = P.m2 * d + P.b2;
else, f = (P.c1 * d + P.c2) * d + P.c3; end
end

function g = dclosed_(P, d)
if d > P.l1, g = P.m1; elseif d > P.l2, g = P.m2; else, g = 2 * P.c1 * d + P.c2; end
end

function dc = sw_knee_(P, p)
% the first length coming down from d_max where F_closed(d) >= p A(d); NaN if none
g = @(d) closed_(P, d) - p * area_(P, d);
steps = 2000;
h = (P.d_max - P.d_min) / steps;
dc = NaN;
if g(P.d_max) >= 0, dc = P.d_max; return; end
hi = P.d_max;
for k = 1:steps
  lo = P.d_max - h * k;
  if g(lo) >= 0
    a = lo; b = hi;
    for i = 1:60
      mid = 0.5 * (a + b);
      if g(mid) >= 0, a = mid; else, b = mid; end
    end
    dc = 0.5 * (a + b);
    return;
  end
  hi = lo;
end
end

function F = sw_force_(P, d, d_dot, p)
if d_dot > 0, F = P.f_ext; return; end
dc = sw_knee_(P, p);
if ~isnan(dc) && d < dc
  F = closed_(P, dc) * ((P.c4 * d + P.c5) * d + P.c6);
else
  F = closed_(P, d);
end
end

function g = sw_dforce_(P, d, d_dot, p)
if d_dot > 0, g = 0; return; end
dc = sw_knee_(P, p);
if ~isnan(dc) && d < dc
  g = closed_(P, dc) * (2 * P.c4 * d + P.c5);
else
  g = dclosed_(P, d);
end
end
";

const ACTUATOR_M: &str = "
function p = act_pressure_(P, d, p_t0)
p_eq = (p_t0 * P.v_t + P.p0 * P.v_d) / (P.v_t + P.v_d);
p = p_eq * ((P.v_t + P.v_d) / (P.v_t + P.v_d + P.area * d))^P.n;
end

function F = act_force_(P, d, p_t0_gauge)
F = P.area * (act_pressure_(P, d, P.p0 + p_t0_gauge) - P.p0);
end

function g = act_dforce_(P, d, p_t0_gauge)
p = act_pressure_(P, d, P.p0 + p_t0_gauge);
g = -P.n * P.area * P.area * p / (P.v_t + P.v_d + P.area * d);
end
";

const TRANSIENT_M: &str = "
function [A, B, C] = tr_ss_(P, p)
% x' = A x + B u, delta = C x (the filtered delta with line resonance)
w = P.omega_n;
if P.beta ~= 0, w = P.omega_n * (p / P.p_ref)^P.beta; end
A = [0, 1; -w * w, -2 * P.zeta * w];
B = [0; w * w / P.k3];
C = [1, 0];
if P.line
  wr = 2 * pi * P.f_r;
  A = [A, zeros(2); wr * wr, 0, 0, 0; 0, 0, 0, 0];
  A(3, :) = [0, 0, 0, 1];
  A(4, :) = [wr * wr, 0, -wr * wr, -2 * P.zeta_r * wr];
  B = [B; 0; 0];
  C = [0, 0, 1, 0];
end
end

function [Phi, G] = disc_(A, B, h)
n = size(A, 1);
E = expm([A * h, B * h; zeros(1, n + 1)]);
Phi = E(1:n, 1:n);
G = E(1:n, n + 1);
end

function [Phi, G] = tr_disc_(P, p, dt)
[A, B] = tr_ss_(P, p);
[Phi, G] = disc_(A, B, dt);
end

function y = tr_response_(P, t, t_c, p)
% delta at the times t (ascending) for a valve step at t_c, exact at every sample
t_s = t_c + P.tau_d;
[A, B, C] = tr_ss_(P, p);
y = zeros(size(t));
x = [];
hc = NaN;
t_prev = t_s;
for k = 1:numel(t)
  if t(k) < t_s, continue; end
  h = t(k) - t_prev;
  if isempty(x)
    [~, x] = disc_(A, B, h);
  else
    if ~(abs(hc - h) <= 1e-9 * max(abs(h), 1e-12))
      [Phi, G] = disc_(A, B, h);
      hc = h;
    end
    x = Phi * x + G;
  end
  y(k) = C * x;
  t_prev = t(k);
end
end

function s = tr_init_(P, p, dt)
% the step evaluator at rest, valve closed; the delay tau_d = (m + f) dt is exact
[A, B, C] = tr_ss_(P, p);
delay = P.tau_d / dt;
whole = floor(delay);
frac = delay - whole;
if frac > 1 - 1e-6, whole = whole + 1; frac = 0; elseif frac < 1e-6, frac = 0; end
[s.phi, s.gamma_now] = disc_(A, B, dt);
s.gamma_prev = zeros(size(B));
if frac > 0
  [phi_late, s.gamma_now] = disc_(A, B, (1 - frac) * dt);
  [~, g_early] = disc_(A, B, frac * dt);
  s.gamma_prev = phi_late * g_early;
end
s.C = C;
s.x = zeros(size(B));
s.past = zeros(whole + 2, 1);
s.delay = whole;
s.head = 1;
end

function [delta, s] = tr_step_(s, u)
% hold u over one sample; delta at its end
n = numel(s.past);
s.past(s.head) = u;
at = mod(s.head - 1 - s.delay, n) + 1;
prev = mod(at - 2, n) + 1;
s.x = s.phi * s.x + s.gamma_now * s.past(at) + s.gamma_prev * s.past(prev);
s.head = mod(s.head, n) + 1;
delta = s.C * s.x;
end
";
