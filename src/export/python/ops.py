# --- backends ---------------------------------------------------------------
# Every function below takes backend="math" (floats), "numpy" (arrays, elementwise)
# or "casadi" (SX/MX symbols). Branches are the backend's if_else, never a Python `if`
# on a value that may be symbolic, so one formula serves all three.


class _MathOps:
    """Floats: the math module; branches and logic on Python bools."""

    name = "math"
    sqrt = staticmethod(math.sqrt)
    exp = staticmethod(math.exp)
    tanh = staticmethod(math.tanh)

    @staticmethod
    def pow(x, y):
        # IEEE pow, as Rust's powf: NaN for a negative base, inf for 0 to a negative power
        if x < 0.0:
            return math.nan
        if x == 0.0 and y < 0.0:
            return math.inf
        return math.pow(x, y)

    @staticmethod
    def sign(x):
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)

    @staticmethod
    def if_else(c, a, b):
        return a if c else b

    @staticmethod
    def logic_and(a, b):
        return bool(a) and bool(b)


class _NumpyOps:
    """Arrays (or scalars) of one shape, elementwise: numpy.where evaluates both branches."""

    name = "numpy"

    def __init__(self, np):
        self.np = np
        self.sqrt, self.exp, self.tanh = np.sqrt, np.exp, np.tanh
        self.sign = np.sign

    def pow(self, x, y):
        with self.np.errstate(invalid="ignore", divide="ignore"):
            return self.np.power(self.np.asarray(x, dtype=float), y)

    def if_else(self, c, a, b):
        return self.np.where(c, a, b)

    def logic_and(self, a, b):
        return self.np.logical_and(a, b)


class _CasadiOps:
    """CasADi SX/MX: if_else, logic_and and the symbolic sqrt, exp, tanh, sign."""

    name = "casadi"

    def __init__(self, ca):
        self.ca = ca
        self.sqrt, self.exp, self.tanh, self.sign = ca.sqrt, ca.exp, ca.tanh, ca.sign

    def pow(self, x, y):
        return x ** y

    def if_else(self, c, a, b):
        # a condition between plain numbers is decided here; a symbolic one by CasADi
        if isinstance(c, bool):
            return a if c else b
        return self.ca.if_else(c, a, b)

    def logic_and(self, a, b):
        if isinstance(a, bool) and isinstance(b, bool):
            return a and b
        return self.ca.logic_and(float(a) if isinstance(a, bool) else a,
                                 float(b) if isinstance(b, bool) else b)


_OPS = {"math": _MathOps()}


def _ops(backend):
    """The operations of a backend: "math", "numpy" or "casadi" (imported on first use)."""
    if backend not in _OPS:
        if backend == "numpy":
            import numpy
            _OPS[backend] = _NumpyOps(numpy)
        elif backend == "casadi":
            import casadi
            _OPS[backend] = _CasadiOps(casadi)
        else:
            raise ValueError("backend must be 'math', 'numpy' or 'casadi', not %r" % (backend,))
    return _OPS[backend]


def _sgn(o, v, width):
    """sgn(v) smoothed as tanh(v / width); width = 0 is the exact sign (sgn(0) = 0)."""
    if width == 0:
        return o.sign(v)
    return o.tanh(v / width)
