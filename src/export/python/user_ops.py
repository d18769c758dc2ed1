# --- user effects' operations ------------------------------------------------
# The functions of the effect-file formulas on each backend, with the library's (Rust
# f64) results where Python's differ: NaN, never an exception, for a value outside a
# function's domain (sqrt(-1), ln(-1)); -inf for ln(0); inf for an overflow and a
# division by zero; round half away from zero; min and max ignore a NaN argument.


def _user_float(f):
    """f on floats, as IEEE arithmetic gives it instead of raising."""
    def g(*x):
        try:
            return float(f(*x))
        except (ValueError, ZeroDivisionError):
            return math.nan
        except OverflowError:
            return math.inf
    return g


def _user_log(f):
    def g(x):
        if x == 0.0:
            return -math.inf
        return _user_float(f)(x)
    return g


def _user_odd(y):
    return math.isfinite(y) and y == int(y) and int(y) % 2 == 1


class _UserMath:
    """Floats."""

    def __init__(self):
        for name in ("exp", "sqrt", "tanh", "sin", "cos", "tan", "asin", "acos",
                     "atan", "asinh", "acosh", "atan2"):
            setattr(self, name, _user_float(getattr(math, name)))
        self.sinh = _user_float(lambda x: math.sinh(x) if abs(x) < 710.0
                                else math.copysign(math.inf, x))
        self.cosh = _user_float(lambda x: math.cosh(x) if abs(x) < 710.0 else math.inf)
        self.ln = self.log = _user_log(math.log)
        self.log2 = _user_log(math.log2)
        self.log10 = _user_log(math.log10)
        self.abs = abs

    @staticmethod
    def div(a, b):
        if b == 0.0:
            if a == 0.0 or a != a:
                return math.nan
            return math.copysign(math.inf, a) * math.copysign(1.0, b)
        return a / b

    @staticmethod
    def pow(x, y):
        try:
            return math.pow(x, y)
        except ValueError:
            # 0 to a negative power is inf (-inf for -0 to an odd one); else no real value
            if x == 0.0 and y < 0.0:
                return math.copysign(math.inf, x) if _user_odd(y) else math.inf
            return math.nan
        except OverflowError:
            return -math.inf if x < 0.0 and _user_odd(y) else math.inf

    @staticmethod
    def atanh(x):
        if abs(x) == 1.0:
            return math.copysign(math.inf, x)
        return _user_float(math.atanh)(x)

    @staticmethod
    def _whole(f, x):
        return x if x != x or x in (math.inf, -math.inf) else float(f(x))

    def floor(self, x):
        return self._whole(math.floor, x)

    def ceil(self, x):
        return self._whole(math.ceil, x)

    def trunc(self, x):
        return self._whole(math.trunc, x)

    def round(self, x):
        if x != x or x in (math.inf, -math.inf):
            return x
        a = abs(x)
        r = math.floor(a)
        return math.copysign(r + 1.0 if a - r >= 0.5 else float(r), x)

    def fract(self, x):
        return x - self.trunc(x)

    @staticmethod
    def cbrt(x):
        if hasattr(math, "cbrt"):
            return math.cbrt(x)
        return math.copysign(abs(x) ** (1.0 / 3.0), x)

    @staticmethod
    def min(a, b):
        return b if a != a else (a if b != b else (a if a <= b else b))

    @staticmethod
    def max(a, b):
        return b if a != a else (a if b != b else (a if a >= b else b))


class _UserNumpy:
    """Arrays, elementwise; numpy's NaN and inf, warnings silenced."""

    def __init__(self, np):
        self.np = np
        for ours, theirs in (("abs", "abs"), ("sqrt", "sqrt"), ("exp", "exp"),
                             ("ln", "log"), ("log", "log"), ("log2", "log2"),
                             ("log10", "log10"), ("tanh", "tanh"), ("sinh", "sinh"),
                             ("cosh", "cosh"), ("sin", "sin"), ("cos", "cos"),
                             ("tan", "tan"), ("asin", "arcsin"), ("acos", "arccos"),
                             ("atan", "arctan"), ("asinh", "arcsinh"),
                             ("acosh", "arccosh"), ("atanh", "arctanh"),
                             ("floor", "floor"), ("ceil", "ceil"), ("trunc", "trunc"),
                             ("cbrt", "cbrt"), ("min", "fmin"), ("max", "fmax"),
                             ("atan2", "arctan2"), ("div", "divide"), ("pow", "power")):
            setattr(self, ours, self._quiet(getattr(np, theirs)))

    def _quiet(self, f):
        np = self.np

        def g(*x):
            with np.errstate(all="ignore"):
                return f(*(np.asarray(a, dtype=float) for a in x))
        return g

    def round(self, x):
        np = self.np
        a = np.abs(np.asarray(x, dtype=float))
        r = np.floor(a)
        return np.copysign(r + (a - r >= 0.5), x)

    def fract(self, x):
        return x - self.trunc(x)


class _UserCasadi:
    """CasADi symbols: the symbolic functions, and the whole-number ones built from
    floor (their derivative is 0 almost everywhere)."""

    def __init__(self, ca):
        self.ca = ca
        for ours, theirs in (("abs", "fabs"), ("sqrt", "sqrt"), ("exp", "exp"),
                             ("ln", "log"), ("log", "log"), ("log10", "log10"),
                             ("tanh", "tanh"), ("sinh", "sinh"), ("cosh", "cosh"),
                             ("sin", "sin"), ("cos", "cos"), ("tan", "tan"),
                             ("asin", "asin"), ("acos", "acos"), ("atan", "atan"),
                             ("asinh", "asinh"), ("acosh", "acosh"), ("atanh", "atanh"),
                             ("floor", "floor"), ("ceil", "ceil"), ("min", "fmin"),
                             ("max", "fmax"), ("atan2", "atan2")):
            setattr(self, ours, getattr(ca, theirs))

    @staticmethod
    def div(a, b):
        return a / b

    @staticmethod
    def pow(x, y):
        return x ** y

    def log2(self, x):
        return self.ca.log(x) / math.log(2.0)

    def trunc(self, x):
        return self.ca.sign(x) * self.ca.floor(self.ca.fabs(x))

    def round(self, x):
        a = self.ca.fabs(x)
        r = self.ca.floor(a)
        return self.ca.sign(x) * (r + self.ca.if_else(a - r >= 0.5, 1.0, 0.0))

    def fract(self, x):
        return x - self.trunc(x)

    def cbrt(self, x):
        return self.ca.sign(x) * self.ca.fabs(x) ** (1.0 / 3.0)


_USER_OPS = {}


def _user_ops(backend):
    """The user effects' operations of a backend (built on first use)."""
    if backend not in _USER_OPS:
        if backend == "math":
            _USER_OPS[backend] = _UserMath()
        elif backend == "numpy":
            _USER_OPS[backend] = _UserNumpy(_ops(backend).np)
        else:
            _USER_OPS[backend] = _UserCasadi(_ops(backend).ca)
    return _USER_OPS[backend]


def _user_arg(x, name):
    """An argument a user effect's term uses: given, not None."""
    if x is None:
        raise ValueError("a user effect's term uses %s: pass %s=..." % (name, name))
    return x
