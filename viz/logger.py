"""Logging a live ``Plant`` run from a user's own script.

    from urvm_mj import Plant
    from urvm_mj.viz import PlantLogger

    plant = Plant()
    with PlantLogger(plant, decimation=10, path="run.rrd", sink="spawn", realtime=True) as log:
        for k in range(5000):
            plant.step(tau=[2.5, 0, 0])
            log.log()                     # samples every `decimation`-th call

``log.step(...)`` does both (``plant.step`` then ``log.log``). Each sample holds the standard
series of ``urvm_mj.records.record`` (eta, nu, q, qd, ee, omega, ua, thrust, voltage, tau,
coupling_wrench, qpos), the samples the experiments save, plus any arrays passed as keywords
(``log.log(s=s)``).
Samples are buffered and sent in bulk every ``flush_every`` samples (or sooner when pacing),
so logging costs little next to the plant.
"""
import time

import numpy as np

from urvm_mj.records import record, stack, state_record

from .case import CaseLogger, names_from
from .recording import FPS, world_coordinates
from .scene import Scene
from .sinks import GRPC_PORT, WEB_PORT, Stream


class PlantLogger:
    """Streams a Plant's run to Rerun. ``decimation``: log every N-th ``log()`` call (1 = all).

    sink: "save" (file only), "spawn", "serve" (see ``urvm_mj.viz.sinks``); realtime=True
    sleeps so the stream runs no faster than simulated time (for watching live).
    series: "full" (the experiments' series: a forward evaluation per sample for the end effector,
    thrust and coupling wrench) or "state" (eta, nu, q, qd, Omega, u_a, inputs; no evaluation,
    cheapest; the scene and end-effector path still come from qpos, no thrust arrows).
    flush_every: samples buffered before a bulk send (a watched stream is also sent every 0.1 s).
    grpc_port, web_port: where "spawn" / "serve" listen. A viewer that cannot be reached is reported
    and the file is written regardless; ``close()`` waits at most ``sinks.FLUSH_TIMEOUT`` s for it.
    ``timing`` accumulates the logger's own cost: sampling the plant (a forward evaluation and
    the coupling wrench) and sending to Rerun.
    """

    def __init__(self, plant, *, decimation=10, path="run.rrd", sink="save", realtime=False, case="run",
                 series="full", flush_every=200, blueprint=None, serve_wait=None, application_id="urvm-mj",
                 grpc_port=GRPC_PORT, web_port=WEB_PORT):
        if int(decimation) < 1:
            raise ValueError(f"decimation must be a positive integer, got {decimation!r}")
        if series not in ("full", "state"):
            raise ValueError(f"series must be 'full' or 'state', got {series!r}")
        self.series = series
        self.plant = plant
        self.decimation = int(decimation)
        self.flush_every = max(1, int(flush_every))
        self.realtime = bool(realtime)
        scene = Scene(plant.model)
        self.case = CaseLogger(case, scene, names=names_from(scene, None), current=self._current)
        self.stream = Stream(path, sink, application_id=application_id, name=case, blueprint=blueprint,
                             serve_wait=serve_wait, grpc_port=grpc_port, web_port=web_port)
        self.path = self.stream.path
        world_coordinates(self.stream.rec)
        self._calls = 0
        self._rows = []
        self._t0_wall = None
        self._t0_sim = None
        self._closed = False
        self._last_flush = time.perf_counter()
        self.timing = {"sample_s": 0.0, "send_s": 0.0}   # where the logger's own time went

    def _current(self, t):
        return self.plant.current(t)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def step(self, *args, **kwargs):
        """``plant.step(*args, **kwargs)`` then ``log()``; returns the plant's new State."""
        s = self.plant.step(*args, **kwargs)
        self.log()
        return s

    def log(self, **extra):
        """Sample the plant now (every ``decimation``-th call); extra arrays join the sample."""
        if self._closed:
            raise RuntimeError("PlantLogger is closed")
        k = self._calls
        self._calls += 1
        if k % self.decimation:
            return
        t0 = time.perf_counter()
        p = self.plant
        extra = {name: np.asarray(v, dtype=float) for name, v in extra.items()}
        if self.series == "full":
            p.forward(*p.inputs)     # derived quantities (ee, thrust, coupling) at this state, not mid-step
            row = record(p, extra)
        else:                         # the state alone: no dynamics evaluated (the scene replays qpos)
            row = state_record(p, extra)
        self._rows.append(row)
        now = time.perf_counter()
        self.timing["sample_s"] += now - t0
        # a watched stream is sent at least every 1/FPS s of wall time (real time) or 0.1 s
        every = 1 / FPS if self.realtime else 0.1
        if len(self._rows) >= self.flush_every or (self.stream.live and now - self._last_flush >= every):
            self.flush()

    def flush(self):
        if not self._rows:
            return
        t0 = time.perf_counter()
        rows = stack(self._rows)
        self._rows = []
        self.case.log(self.stream.rec, rows)
        self._last_flush = time.perf_counter()
        self.timing["send_s"] += self._last_flush - t0
        if self.realtime and self.stream.live:
            t = float(rows["t"][-1])
            if self._t0_wall is None:
                self._t0_wall, self._t0_sim = time.perf_counter(), float(rows["t"][0])
            lag = self._t0_wall + (t - self._t0_sim) - time.perf_counter()
            if lag > 0:
                time.sleep(lag)

    def close(self):
        if self._closed:
            return
        self.flush()
        self._closed = True
        self.stream.close()
