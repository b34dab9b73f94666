"""``Drive``: the vehicle's low-level loop alone as the voltage source of a run — a body wrench or a
thrust demand through ``ThrusterDriver`` (allocation + model-based thruster control with its u_a
observer, eq 6.40-6.45), every ``hold`` plant steps (its zero-order hold). The thruster-control
experiment (a thrust step on one thruster) and the ``station_keeping_wrench`` task drive this way.

Copies and pickles: the compiled driver (``compiled()``: a C handle, the u_a observer's state in C)
is never shared; a copy gets its own, rebuilt when it is first used and given the original's state,
so the copy drives on bit for bit as the original would (tests/loop/test_compiled_loop.py)."""
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from ..control import ThrusterDriver
from ..control.compiled_keeper import NativeDriver
from ..model import Model
from ..plant.threads import Claim
from .compiled_loop import CONTROLLER


@dataclass
class Drive:
    """desc: the description whose thrusters the driver models (its Healey parameters and layout).
    demand: a body wrench [X Y Z K M N] (kind "wrench") or one thrust per thruster (kind "thrust"),
    editable between runs (``set_demand``). shroud_speeds: u0 of eq 4.44 from the measured nu (the
    current unknown), else u0 = 0 (``ThrustController`` called without u0)."""
    desc: Any
    demand: Any = None
    kind: str = "thrust"
    hold: int = 1
    shroud_speeds: bool = False
    allocation: str = "even"
    voltage_limit: Optional[float] = None
    k_fb: float = -1.0
    period: float = 0.001
    discrete_gain: bool = True
    driver: Any = field(init=False, repr=False)

    def __post_init__(self):
        if self.kind not in ("wrench", "thrust"):
            raise ValueError(f"Drive.kind must be 'wrench' or 'thrust', got {self.kind!r}")
        if not (isinstance(self.hold, int) and self.hold >= 1):
            raise ValueError(f"Drive.hold must be a whole number of plant steps >= 1, got {self.hold!r}")
        self.driver = ThrusterDriver(self.desc, allocation=self.allocation, voltage_limit=self.voltage_limit,
                                     k_fb=self.k_fb, period=self.period, discrete_gain=self.discrete_gain)
        self.set_demand(self.demand)
        self._native = None
        self._native_state = None      # a copy's compiled-driver state, until compiled() builds it

    @property
    def size(self):
        return 6 if self.kind == "wrench" else self.driver.thrusters.n

    def set_demand(self, demand):
        d = np.zeros(self.size) if demand is None else np.array(demand, dtype=float).reshape(-1)
        if d.shape != (self.size,) or not np.all(np.isfinite(d)):
            raise ValueError(f"Drive: the {self.kind} demand must be {self.size} finite numbers, "
                             f"got {demand!r}")
        self.demand = d

    def reset(self):
        self.driver.reset()
        if self._native is not None:
            with Claim(self._native.handle.value, CONTROLLER):    # not while a loop runs it elsewhere
                self._native.reset()

    def compiled(self):
        """The compiled driver (``control.compiled_keeper.NativeDriver``), built on first use (in a copy: with
        the state the original's had when it was copied)."""
        if self._native is None:
            native = NativeDriver(self.driver, Model(self.desc))
            if self._native_state is not None:
                native.set_state(self._native_state)
            self._native, self._native_state = native, None
        return self._native

    def __getstate__(self):
        st = dict(self.__dict__)
        native = st.pop("_native")
        if native is not None:
            with Claim(native.handle.value, CONTROLLER):
                st["_native_state"] = native.state()
        return st

    def __setstate__(self, st):
        self.__dict__.update(st)
        self._native = None

    def __call__(self, m, R=None):
        """Python reference: the voltages for Measurement m (``ThrusterDriver`` / ``ThrustController``)."""
        u0 = self.driver.shroud_speeds(m.nu, np.eye(3) if R is None else R) if self.shroud_speeds else None
        if self.kind == "wrench":
            return self.driver(self.demand, m.omega, m.t, u0=u0)
        return self.driver.thrusters(self.demand, m.omega, m.t, u0=u0)

    def last(self):
        tc = self.driver.thrusters
        return {"thrust_cmd": tc.last["thrust_cmd"].copy(), "ua_est": tc.ua_est.copy(),
                "omega_d": np.asarray(tc.last["omega_d"]).copy()}
