"""The contract every fuzz property of tests/fuzz checks, and the strategies they share.

For any input, a public call either
  * works, and everything it returns (state, accelerations, voltages, observations, rewards) is
    finite; or
  * raises one of the documented exception types:
      - ``ValueError``: a value of the right kind but wrong (length, sign, range, NaN/inf, unknown
        option or annotation, malformed MJCF), its message naming the offending field (argument,
        state component, annotation key or body + field);
      - ``TypeError``: a value of the wrong kind (a string, dict, complex or None where numbers are
        needed), its message naming the field;
      - ``FileNotFoundError``: an MJCF path that does not exist, naming the path;
      - ``urvm_mj.SimulationDiverged``: a step whose state stops being finite (e.g. a 1e6 V thruster
        command), with its time and last finite state; the plant is left at that last finite state;
      - the user's own exception, raised by the user's own code (a current function) from the call
        that ran it, as itself or as the ``__cause__`` of the exception raised;
and, either way, nothing is written to stderr and no warning is issued (the tests capture both),
the process does not crash (the suite runs under ASan/UBSan in ``.ci/sanitize``) and does not hang
(hypothesis' per-example deadline, and conftest's watchdog that kills a stuck test).
"""
import logging
import math
import warnings

import numpy as np
from hypothesis import strategies as st

from urvm_mj import SimulationDiverged
from urvm_mj.plant import backends

# the backends this process can run (the native one needs the built plugin)
BACKENDS = ("native", "python") if backends.native_available()[0] else ("python",)
DOCUMENTED = (ValueError, TypeError, FileNotFoundError, SimulationDiverged)


class UserError(Exception):
    """Raised by the fuzz suite's own current functions: must surface as itself (or as a cause)."""


def is_user_error(e):
    while e is not None:
        if isinstance(e, UserError):
            return True
        e = e.__cause__
    return False


def assert_names(e, *names):
    """The exception's message names at least one of ``names`` (the field, in any of its spellings)."""
    msg = str(e)
    which = " or ".join(map(repr, names))
    assert any(n in msg for n in names), f"{type(e).__name__} does not name {which}: {msg!r}"


class Quiet:
    """Context manager: the code inside writes nothing to stderr (pytest's capfd), warns nothing and
    logs no warning (the mujoco bindings route MuJoCo's warnings, e.g. "Nan, Inf or huge value in
    CTRL", through absl logging, which pytest captures but a user's process prints on stderr).

    ``allow``: exact stderr lines (or logged messages) tolerated (only MuJoCo's own XML parser
    warning about a literal NaN in the file the user wrote, which MuJoCo prints before urvm-mj sees
    the model)."""

    def __init__(self, capfd, allow=()):
        self.capfd, self.allow = capfd, tuple(allow)

    def __enter__(self):
        self.capfd.readouterr()
        self._w = warnings.catch_warnings(record=True)
        self.caught = self._w.__enter__()
        warnings.simplefilter("always")
        self.logged = []
        self._log = logging.Handler(logging.WARNING)
        self._log.emit = self.logged.append
        logging.getLogger().addHandler(self._log)
        return self

    def __exit__(self, *exc):
        self._w.__exit__(*exc)
        logging.getLogger().removeHandler(self._log)
        err = "\n".join(line for line in self.capfd.readouterr().err.splitlines()
                        if line.strip() and line.strip() not in self.allow)
        assert not err, f"stderr noise: {err[:2000]!r}"
        assert not self.caught, f"warnings issued: {[str(w.message) for w in self.caught]}"
        # MuJoCo's "WARNING: <text>" on stderr is a WARNING record "<text>" when logged
        logged = [r.getMessage() for r in self.logged
                  if not {r.getMessage().strip(), f"WARNING: {r.getMessage().strip()}"} & set(self.allow)]
        assert not logged, f"warnings logged: {logged}"
        return False


def finite(*arrays):
    for a in arrays:
        a = np.asarray(a, dtype=float)
        assert np.all(np.isfinite(a)), f"non-finite result: {a.tolist()}"


def absurd(x):
    """Finite but physically absurd: an entry of at least 1e6 in magnitude (the smallest of HUGE:
    1e6 m/s, rad/s, V). Such an input may legitimately end in a divergence or an unreachable command,
    reported as such; a moderate one may not."""
    try:
        a = np.asarray(x, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return False
    return a.size > 0 and bool(np.all(np.isfinite(a))) and float(np.max(np.abs(a))) >= min(HUGE)


def state_vector(s):
    return np.concatenate((np.atleast_1d(s.t), s.eta, s.nu, s.q, s.qd, s.omega, s.ua))


# -- input strategies -------------------------------------------------------------------------
HUGE = (1e6, -1e9, 1e15, 1e150, -1e300, 1.7e308)
SPECIAL = (math.nan, math.inf, -math.inf)


def finite_floats(bound=10.0):
    return st.floats(-bound, bound, allow_nan=False, allow_infinity=False)


def vectors(n, bound=10.0):
    """Any input a caller might pass for an n-vector field: valid ones (lists, tuples, arrays of
    several dtypes) and invalid ones (wrong length, NaN/inf, huge, strings, complex, dicts, None
    entries, nested, scalars)."""
    ok = st.lists(finite_floats(bound), min_size=n, max_size=n)
    entry = st.one_of(finite_floats(bound), st.sampled_from(SPECIAL + HUGE))
    return st.one_of(
        ok,
        ok.map(tuple),
        ok.map(np.array),
        ok.map(lambda v: np.array(v, dtype=np.float32)),
        st.lists(st.integers(-5, 5), min_size=n, max_size=n).map(lambda v: np.array(v, dtype=np.int64)),
        st.lists(finite_floats(bound), min_size=0, max_size=n + 3).filter(lambda v: len(v) != n),
        st.lists(entry, min_size=n, max_size=n),                          # NaN, inf, huge entries
        st.sampled_from(SPECIAL + HUGE),                                  # a scalar
        st.lists(st.sampled_from(["1", "x", "", "nan"]), min_size=n, max_size=n),
        st.text(max_size=5),
        st.lists(st.complex_numbers(max_magnitude=5, allow_nan=False), min_size=n, max_size=n),
        st.just({"x": 1.0}),
        st.just([None] * n),
        ok.map(lambda v: [v]),                                            # nested (1, n)
        st.just(np.zeros((n, 2))),
        st.just(np.array([True] * n)),
    )
