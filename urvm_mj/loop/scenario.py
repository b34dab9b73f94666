"""Self-contained closed-loop runs: a ``Scenario`` (everything that defines one run, plain data) ->
``run`` -> an ``Outcome`` (status, message, series, wall time); ``run_many`` runs a list of them on
threads. Each run builds its own Plant and StationKeeper and shares nothing mutable with the others,
and the compiled loop releases the GIL, so the outcomes are the same bits whatever the thread count
(tests/loop/test_run_many.py) and two threads run ~2x as many loops as one on two cores
(``urvm-mj bench control``).

A run that diverges or raises -- including a Scenario whose Plant or StationKeeper cannot be built
from its fields -- is an Outcome with status "diverged" / "error" and the message, never an exception
out of ``run_many``: a sweep keeps its other rows (tests/loop/test_run_many.py). The fields that can be
checked without building anything are checked when the Scenario is made, so a bad value is named at
once (``Scenario.__post_init__``).
"""
import copy
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Optional

from .. import checks
from ..control import SMCGains, StationKeeper
from ..model import URVM
from ..plant import Plant, SimulationDiverged
from ..plant.mjcf_options import check_integrator, check_timestep
from ..scenarios import THESIS_TORQUES
from .closed_loop import closed_loop

CASES = ("controlled", "released", "fixed")
SERIES = ("state", "full", None)
BACKENDS = (None, "native", "python")
MODELS = ("aba", "newton-euler")
INERTIAS = ("gains", "model")
STATE_FIELDS = ("t", "eta", "nu", "q", "qd", "omega", "ua")
SEED_LIMIT = 1 << 64          # the sensors' seeds are 64-bit (``Sensors.reseed``)


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run (thesis 6.4 station keeping by default).

    case: "controlled" (free vehicle, the station keeper drives the thrusters), "released" (free
    vehicle, no thrusters) or "fixed" (welded vehicle: the pilot's ideal path).
    initial: None or a dict of State fields (eta, nu, q, qd, omega, ua) set on the plant at t = 0.
    desc: the controller's description (default: the thesis URVM ``estimated(estimate_scale,
    added_mass_coriolis=False, thrusters=False)``, as the station-keeping experiment).
    sensors: a ``urvm_mj.control.sensors`` model (copied per run) or None (perfect measurement).
    mjcf: anything ``Plant`` takes (None: the shipped thesis vehicle).
    series: "state" (cheap: state, inputs, controller diagnostics), "full" (``records.record`` per
    sample: ee, coupling wrench, thrust) or None (no series; the final state only).
    seed: None, or a seed the run's sensors are reseeded with (a sweep gives each row its own, so a
    row can be replayed alone); None keeps the sensors' own seed.

    integrator, timestep: as ``Plant`` takes them (None: what the MJCF's ``<option>`` writes).

    Checked when made (a ValueError naming ``Scenario.<field>`` and the value): duration, timestep
    (> 0, at most ``urvm_mj.plant.mjcf_options.MAX_TIMESTEP``, and the duration at least one step),
    period, estimate_scale, voltage_limit (None or > 0), integrator, case, model, inertia, series,
    backend, record_every (a whole number >= 1), current_known (a bool), seed (None or an integer in
    [0, 2**64)) and the keys of ``initial``. What only a build can check (an MJCF, gains, dofs, thrust
    limits, the values in ``initial``) fails in ``run`` as an Outcome with status "error".
    """
    duration: float = 10.0
    tau: Any = THESIS_TORQUES
    current: Any = None
    current_known: bool = True
    initial: Optional[dict] = None
    desc: Any = None
    estimate_scale: float = 1.6
    gains: Any = None
    dofs: tuple = ("x", "y", "psi")
    model: str = "aba"
    inertia: str = "gains"
    allocation: str = "even"
    period: float = 0.001
    voltage_limit: Optional[float] = None
    thrust_limit: Any = None
    sensors: Any = None
    mjcf: Any = None
    integrator: str = "rk4"
    timestep: float = 0.001
    case: str = "controlled"
    record_every: int = 10
    series: Optional[str] = "state"
    backend: Optional[str] = None
    seed: Optional[int] = None

    def __post_init__(self):
        for name, options in (("case", CASES), ("series", SERIES), ("backend", BACKENDS), ("model", MODELS),
                              ("inertia", INERTIAS)):
            _one_of(getattr(self, name), f"Scenario.{name}", options)
        if self.integrator is not None:
            check_integrator(self.integrator, "Scenario.integrator")
        if self.timestep is None:       # the MJCF's: known once the Plant is built
            checks.scalar(self.duration, "Scenario.duration", positive=True)
        else:
            checks.run_steps(self.duration, check_timestep(self.timestep, "Scenario.timestep (s)"),
                             "Scenario.duration")
        checks.scalar(self.period, "Scenario.period (s)", positive=True)
        checks.scalar(self.estimate_scale, "Scenario.estimate_scale", positive=True)
        if self.voltage_limit is not None:
            checks.scalar(self.voltage_limit, "Scenario.voltage_limit (V)", positive=True)
        checks.count(self.record_every, "Scenario.record_every", minimum=1)
        if not isinstance(self.current_known, bool):
            raise ValueError(f"Scenario.current_known must be True or False, got "
                             f"{type(self.current_known).__name__} {self.current_known!r}")
        if self.seed is not None:
            seed = checks.count(self.seed, "Scenario.seed")
            if seed >= SEED_LIMIT:
                raise ValueError(f"Scenario.seed must be < 2**64, got {seed}")
        if self.initial is not None:
            if not isinstance(self.initial, dict):
                raise ValueError(f"Scenario.initial must be None or a dict of State fields {STATE_FIELDS}, "
                                 f"got {type(self.initial).__name__} {self.initial!r}")
            unknown = sorted(map(repr, set(self.initial) - set(STATE_FIELDS)))
            if unknown:
                raise ValueError(f"Scenario.initial: unknown State field(s) {', '.join(unknown)}; the fields "
                                 f"are {STATE_FIELDS}")


def _one_of(value, name, options):
    try:
        ok = any(value is o or (isinstance(value, str) and value == o) for o in options)
    except Exception:       # an object whose == raises is not one of the options either
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {options}, got {type(value).__name__} {value!r}")


@dataclass
class Outcome:
    """What a run gave: status "ok" | "diverged" | "error", its message ("" when ok), the series
    (dict of arrays, time first; {} when the run failed), the wall time and the scenario."""
    status: str
    message: str
    series: dict
    wall_s: float
    scenario: Scenario = field(repr=False, default=None)
    plant: Any = field(repr=False, default=None)
    keeper: Any = field(repr=False, default=None)

    @property
    def ok(self):
        return self.status == "ok"


_templates = {}
_templates_lock = threading.Lock()


def _template_key(sc):
    src = sc.mjcf
    if not (src is None or isinstance(src, (str, os.PathLike))):
        return None
    return (None if src is None else str(src), sc.case, sc.integrator,
            None if sc.timestep is None else float(sc.timestep))


def build(sc):
    """(plant, keeper or None) of a Scenario. Plants of the same source and options are deep copies of
    one compiled template (an exact model copy: the same bits as compiling again, ~1 ms instead of a
    compilation)."""
    key = _template_key(sc)
    opts = dict(fixed_base=sc.case == "fixed", thrusters=sc.case == "controlled", integrator=sc.integrator,
                timestep=sc.timestep)
    if key is None:
        plant = Plant(sc.mjcf, **opts)
    else:
        with _templates_lock:
            tpl = _templates.get(key)
            if tpl is None:
                tpl = _templates[key] = Plant(sc.mjcf, **opts)
            plant = copy.deepcopy(tpl)
    plant.set_current(sc.current)
    if sc.initial:
        plant.set_state(**sc.initial)
    keeper = None
    if sc.case == "controlled":
        desc = sc.desc
        if desc is None:
            desc = URVM.thesis().estimated(scale=sc.estimate_scale, added_mass_coriolis=False,
                                           thrusters=False)
        gains = SMCGains.thesis() if sc.gains is None else sc.gains
        keeper = StationKeeper(desc, gains=gains, dofs=sc.dofs, model=sc.model, period=sc.period,
                               allocation=sc.allocation, voltage_limit=sc.voltage_limit,
                               thrust_limit=sc.thrust_limit, inertia=sc.inertia)
    return plant, keeper


def _sensors(sc):
    if sc.sensors is None:
        return None
    s = copy.deepcopy(sc.sensors)
    if sc.seed is not None and hasattr(s, "reseed"):
        s.reseed(sc.seed)
    s.reset()
    return s


def run(sc, *, keep=False):
    """Run one Scenario into an Outcome; never raises for what the Scenario holds: a Plant or keeper
    that cannot be built from it, a run that fails or diverges, a pilot or current that raises are all
    an Outcome with the error (only KeyboardInterrupt and other non-``Exception`` signals pass).
    keep: also return the plant and keeper in the Outcome (at their final state; None if not built)."""
    if not isinstance(sc, Scenario):
        raise ValueError(f"run: need a urvm_mj.loop.Scenario, got {type(sc).__name__} {sc!r}")
    t0 = time.perf_counter()
    plant = keeper = None
    try:
        plant, keeper = build(sc)
        series = closed_loop(plant, sc.duration, sc.tau, keeper=keeper, current_known=sc.current_known,
                             record_every=sc.record_every, series=sc.series, backend=sc.backend,
                             sensors=_sensors(sc))
        status, msg = "ok", ""
    except SimulationDiverged as e:
        series, status, msg = {}, "diverged", str(e)
    except Exception as e:       # a row with its message: a sweep keeps going
        series, status, msg = {}, "error", f"{type(e).__name__}: {e}"
    out = Outcome(status, msg, series, time.perf_counter() - t0, scenario=sc)
    if keep:
        out.plant, out.keeper = plant, keeper
    return out


def run_many(scenarios, threads=None, *, callback=None):
    """Outcomes of ``scenarios`` in their order, run on ``threads`` threads (default: one per core; a
    whole number >= 1, True refused). callback(i, outcome) is called as each finishes (from the worker
    thread). Every Scenario gives an Outcome (``run``): none can abort the batch."""
    scenarios = list(scenarios)
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise ValueError(f"run_many: scenarios[{i}] must be a urvm_mj.loop.Scenario, got "
                             f"{type(sc).__name__} {sc!r}")
    if threads is None:
        threads = os.cpu_count() or 1
    threads = checks.count(threads, "run_many: threads", minimum=1)
    if callback is not None and not callable(callback):
        raise ValueError(f"run_many: callback must be callable (i, outcome) or None, got {callback!r}")

    def one(i):
        o = run(scenarios[i])
        if callback is not None:
            callback(i, o)
        return o

    if threads == 1 or len(scenarios) <= 1:
        return [one(i) for i in range(len(scenarios))]
    with ThreadPoolExecutor(max_workers=min(threads, len(scenarios))) as pool:
        return list(pool.map(one, range(len(scenarios))))
