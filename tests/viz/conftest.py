"""Small inputs for the viz tests: short runs built directly (not the 10 s experiments)."""
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from urvm_mj.experiments import ExperimentResult, fixed_base, mobile_base
from urvm_mj.experiments.run_loop import simulate


@pytest.fixture(scope="session")
def mobile():
    return mobile_base(duration=0.2, progress=False)


@pytest.fixture(scope="session")
def fixed():
    return fixed_base(duration=0.2, progress=False)


@pytest.fixture(scope="session")
def thrusting():
    """Released vehicle with thrusters driven (different voltage per thruster), a constant
    current, and control-style series (s, boundary_layer with named DOFs) so every part of the scene and
    the generic series path is exercised."""
    from urvm_mj import Plant
    plant = Plant(current=[0.1, -0.2, 0.05])
    volts = np.array([8.0, -6.0, 4.0, 2.0])
    c = simulate(plant, 0.1, voltage=lambda t: volts, tau=lambda t: np.array([1.0, 0.0, 0.0]),
                 record_every=5, progress=False)
    T = len(c["t"])
    c["s"] = np.stack([np.sin(10 * c["t"]), np.cos(10 * c["t"]), c["t"]], axis=1)
    c["boundary_layer"] = np.full((T, 3), 0.02)
    c["wrench_cmd"] = np.tile(np.arange(6.0), (T, 1))
    res = ExperimentResult("station-keeping", {"controlled": c}, {}, model=plant.model,
                           info={"dofs": ["x", "y", "psi"], "current": [0.1, -0.2, 0.05]})
    return res, plant


class Recording:
    """A written .rrd read back: chunks by entity path, with helpers for temporal columns."""

    def __init__(self, path):
        self.store = rr.chunk.RrdReader(str(path)).stream().collect()
        self.chunks = {}
        for ch in self.store.stream().to_chunks():
            self.chunks.setdefault(ch.entity_path, []).append(ch)

    @property
    def entities(self):
        return set(self.chunks)

    def timelines(self):
        return {name for chs in self.chunks.values() for ch in chs for name in ch.timeline_names}

    def column(self, entity, component, timeline="sim_time"):
        """(times in s, values) of a temporal component, time-sorted, over all chunks."""
        ts, vs = [], []
        for ch in self.chunks.get(entity, []):
            if ch.is_static:
                continue
            rb = ch.to_record_batch()
            if component not in rb.schema.names:
                continue
            idx = rb.column(timeline)
            if pa.types.is_duration(idx.type):   # exact nanoseconds (timedelta would round to us)
                ts += [x * 1e-9 for x in idx.cast(pa.int64()).to_pylist()]
            else:
                ts += idx.to_pylist()
            vs += rb.column(component).to_pylist()
        order = np.argsort(ts, kind="stable")
        return np.asarray(ts)[order], [vs[i] for i in order]

    def static(self, entity, component):
        for ch in self.chunks.get(entity, []):
            if ch.is_static:
                d = ch.to_record_batch().to_pydict()
                if component in d:
                    return d[component][-1]
        return None


@pytest.fixture
def read():
    return Recording
