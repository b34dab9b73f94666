"""A study: a named space, a builder of each sample's closed-loop runs and a metrics function.

``Study.scenarios(params, seed, duration) -> {case: Scenario}`` says which runs one sample needs (e.g. the
welded-vehicle ideal, the ABA and the Newton-Euler controllers); ``Study.metrics(params, outcomes)
-> {name: float}`` reduces their Outcomes (``urvm_mj.loop``) to the row's numbers. ``evaluate``
turns samples into rows; a sample whose builder raises, whose run diverges or errs, or whose
metrics raise is a row with that status and message (its metrics NaN), never an exception.

A row: id, index, seed, the parameters, the metrics (float64, NaN when absent), status ("ok",
"diverged", "error"), message, wall_s (the runs' wall time: the only column that differs between
two runs of the same study).
"""
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable, Optional

from ..loop import Scenario, run_many
from .spaces import Space, sample_id, sample_seed

FIXED = ("id", "index", "seed")
TAIL = ("status", "message", "wall_s")


class StudyError(ValueError):
    """A study that cannot run as asked (unknown name, bad option, folder in the way); the message says
    what to do."""


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    space: Space
    scenarios: Callable
    metrics: Callable
    metric_names: tuple
    samples: int = 100            # the default count (a grid: its size)
    duration: float = 10.0        # s, of every run (``--duration`` overrides it)
    summary: Optional[Callable] = None     # columns -> dict, added to metrics.json
    figures: Optional[Callable] = None     # (columns, folder, plt) -> None

    def __post_init__(self):
        clash = sorted(set(self.space.names) & (set(self.metric_names) | set(FIXED) | set(TAIL)))
        if clash:
            raise ValueError(f"Study {self.name!r}: names used both as parameter and column: {clash}")
        if len(set(self.metric_names)) != len(self.metric_names):
            raise ValueError(f"Study {self.name!r}: metric names repeat")

    @property
    def columns(self):
        return (*FIXED, *self.space.names, *self.metric_names, *TAIL)

    def sample_count(self, samples=None):
        """``samples`` checked (None: the default; a grid study: its size, and at most its size)."""
        size = self.space.size
        if samples is None:
            return size if size is not None else self.samples
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise StudyError(f"study {self.name!r}: --samples must be a whole number >= 1, got {samples!r}")
        if size is not None and samples > size:
            raise StudyError(f"study {self.name!r}: --samples {samples} is more than its grid's {size} "
                             f"points")
        return samples

    def sample(self, index, seed):
        """(index, sample seed, params) of sample ``index`` of this study run with ``seed``."""
        return index, sample_seed(seed, index), self.space.sample(index, seed)


class OutcomeCache:
    """Outcomes of identical Scenarios (e.g. one welded-vehicle ideal shared by many samples), per
    process: a run gives the same bits every time, so reusing one changes no row (wall_s 0)."""

    def __init__(self, size=32):
        self.size, self._d, self._lock = size, OrderedDict(), threading.Lock()

    def get(self, sc):
        try:
            with self._lock:
                out = self._d.get(sc)
                if out is not None:
                    self._d.move_to_end(sc)
                return out
        except Exception:       # an unhashable or uncomparable field (a dict of initial state): not cached
            return None

    def put(self, sc, outcome):
        if outcome.status != "ok":
            return
        try:
            with self._lock:
                self._d[sc] = outcome
                while len(self._d) > self.size:
                    self._d.popitem(last=False)
        except Exception:
            pass


_CACHE = OutcomeCache()


def _failed(study, index, seed, params, status, message, wall):
    row = {"id": sample_id(index), "index": index, "seed": seed, **params}
    row.update({m: math.nan for m in study.metric_names})
    row.update({"status": status, "message": message, "wall_s": wall})
    return row


def make_row(study, index, seed, params, outcomes):
    wall = float(sum(o.wall_s for o in outcomes.values()))
    bad = [(case, o) for case, o in outcomes.items() if o.status != "ok"]
    if bad:    # the first failed run's status; every failed run's message
        msg = "; ".join(f"{case}: {o.message}" for case, o in bad)
        return _failed(study, index, seed, params, bad[0][1].status, msg, wall)
    try:
        m = study.metrics(params, outcomes)
        unknown = sorted(set(m) - set(study.metric_names))
        if unknown:
            raise ValueError(f"the metrics function returned names the study does not declare: {unknown}")
        values = {k: float(m.get(k, math.nan)) for k in study.metric_names}
    except Exception as e:
        return _failed(study, index, seed, params, "error", f"metrics: {type(e).__name__}: {e}", wall)
    row = {"id": sample_id(index), "index": index, "seed": seed, **params, **values}
    row.update({"status": "ok", "message": "", "wall_s": wall})
    return row


def _cases(cases):
    """The builder's {case: Scenario}, checked: anything else is that sample's error row."""
    if not isinstance(cases, dict) or not cases:
        raise ValueError(f"the scenarios function must return a non-empty dict {{case: Scenario}}, got "
                         f"{type(cases).__name__} {cases!r}"[:300])
    for case, sc in cases.items():
        if not isinstance(case, str) or not isinstance(sc, Scenario):
            raise ValueError(f"the scenarios function must return {{case name: Scenario}}, got "
                             f"{case!r}: {type(sc).__name__}"[:300])
    return cases


def evaluate(study, samples, threads=1, cache=_CACHE):
    """Rows of ``samples`` [(index, seed, params)], their runs batched on ``threads`` threads."""
    built, flat, rows = [], [], {}
    for index, seed, params in samples:
        try:
            cases = _cases(study.scenarios(params, seed, study.duration))
        except Exception as e:
            msg = f"scenario: {type(e).__name__}: {e}"
            rows[index] = _failed(study, index, seed, params, "error", msg, 0.0)
            continue
        built.append((index, seed, params, list(cases)))
        flat.extend(cases.values())
    todo, where, hits, first = [], {}, {}, {}
    for k, sc in enumerate(flat):
        hit = cache.get(sc) if cache is not None else None
        if hit is not None:
            hits[k] = type(hit)(hit.status, hit.message, hit.series, 0.0, scenario=hit.scenario)
            continue
        try:                  # the same Scenario twice in one batch runs once
            j = first.setdefault(sc, len(todo))
        except Exception:     # unhashable or uncomparable: run on its own
            j = len(todo)
        where[k] = j
        if j == len(todo):
            todo.append(sc)
    done = run_many(todo, threads=threads) if todo else []
    if cache is not None:
        for sc, o in zip(todo, done):
            cache.put(sc, o)
    outs = [hits[k] if k in hits else done[where[k]] for k in range(len(flat))]
    k = 0
    for index, seed, params, names in built:
        rows[index] = make_row(study, index, seed, params, dict(zip(names, outs[k:k + len(names)])))
        k += len(names)
    return [rows[i] for i, _, _ in samples]
