"""Evaluate an exported sysid_model.py on the grids of a JSON file; print JSON.

Used by tests/export_python.rs: python3 check_python.py MODULE_DIR GRIDS.json.
Every backend that imports (math always; numpy and casadi when installed) evaluates
the functions the module has; the test compares them with sysid's own evaluation.
"""
import json
import sys

sys.path.insert(0, sys.argv[1])
import sysid_model as m  # noqa: E402

grids = json.load(open(sys.argv[2]))
try:
    import numpy as np
except ImportError:
    np = None
try:
    import casadi as ca
except ImportError:
    ca = None


def ev(backend, f, rows):
    """f over rows: one call per row (math) or one call on columns (numpy)."""
    if backend == "math":
        return [float(f(*row, backend="math")) for row in rows]
    cols = [np.array(c, dtype=float) for c in zip(*rows)]
    return [float(v) for v in np.asarray(f(*cols, backend="numpy"), dtype=float).ravel()]


def numeric(backend):
    r = {}
    kinds = m.PROVENANCE
    if "pump" in kinds:
        g = grids["pump"]
        r["pump_force"] = ev(backend, lambda d, v, p, backend: m.pump_force(d, v, p, width=0, backend=backend), g)
        r["pump_force_default_width"] = ev(backend, m.pump_force, g)
        r["pump_dforce_dd"] = ev(backend, m.pump_dforce_dd, g)
    if "actuator" in kinds:
        g = grids["actuator"]
        r["actuator_force_static"] = ev(backend, m.actuator_force_static, g)
        r["actuator_dforce_dd"] = ev(backend, m.actuator_dforce_dd, g)
        r["actuator_force"] = ev(backend, lambda d, v, p, backend: m.actuator_force(d, v, p, width=0, backend=backend), grids["actuator_moving"])
    if "transient" in kinds:
        nx = m.TRANSIENT_NX
        for k in range(nx):
            r["transient_rhs_%d" % k] = ev(backend, lambda *a, backend, k=k: m.transient_rhs(list(a[:nx]), a[nx], a[nx + 1], backend=backend)[k], grids["rhs%d" % nx])
        r["transient_delta"] = ev(backend, m.transient_delta, grids["delta"])
        r["transient_valve"] = ev(backend, m.transient_valve, grids["valve"])
    if "pump" in kinds and "actuator" in kinds and "transient" in kinds:
        def lumped(f):
            def g(d, v, p, valve, t, backend):
                return f(d, v, p, valve, m.transient_delta(t, p, backend=backend), backend=backend)
            return g
        r["pneumatic_force"] = ev(backend, lumped(lambda *a, backend: m.pneumatic_force(*a, width=0, backend=backend)), grids["lumped"])
        r["pneumatic_dforce_dd"] = ev(backend, lumped(m.pneumatic_dforce_dd), grids["lumped"])
    return r


def symbolic():
    """CasADi: the force and its jacobian in d from symbols d, d_dot, p, valve, delta."""
    r = {}
    rows = grids["lumped"]
    if all(k in m.PROVENANCE for k in ("pump", "actuator", "transient")):
        d, v, p, valve, delta = (ca.SX.sym(n) for n in ("d", "d_dot", "p", "valve", "delta"))
        f = m.pneumatic_force(d, v, p, valve, delta, backend="casadi")
        fun = ca.Function("f", [d, v, p, valve, delta], [f, ca.jacobian(f, d)])
        deltas = [m.transient_delta(t, pp) for (_, _, pp, _, t) in rows]
        cols = [[row[i] for row in rows] for i in range(4)] + [deltas]
        fv, jv = fun.map(len(rows))(*[ca.DM(c).T for c in cols])
        r["pneumatic_force"] = [float(x) for x in ca.vec(fv).full().ravel()]
        r["pneumatic_dforce_dd"] = [float(x) for x in ca.vec(jv).full().ravel()]
    if "transient" in m.PROVENANCE:
        # the jacobian of the right-hand side in x is A(p)
        nx = m.TRANSIENT_NX
        x, p = ca.SX.sym("x", nx), ca.SX.sym("p")
        rhs = ca.vertcat(*m.transient_rhs([x[i] for i in range(nx)], 1.0, p, backend="casadi"))
        jac = ca.Function("a", [x, p], [ca.jacobian(rhs, x)])
        r["transient_a"] = [float(v) for q in grids["pressures"] for v in jac(ca.DM.zeros(nx), q).full().ravel()]
    return r


out = {"math": numeric("math")}
out["numpy"] = numeric("numpy") if np is not None else None
out["casadi"] = symbolic() if ca is not None else None
print(json.dumps(out))
