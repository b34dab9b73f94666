"""Soak: 10^6 native plant steps, a Python-backend run, and 1000 create/destroy cycles of Plant and
of the station-keeping env, with flat memory.

Memory is the process's resident set size (/proc/self/statm, Linux; the tests skip elsewhere)
after a warm-up (first-use caches: MuJoCo's plugin table, numpy, the env's specs) and at the end,
after ``gc.collect()``. Each test prints the growth (``pytest -rA`` shows it; it is also in the
assertion message) and asserts a bound well above allocator noise (glibc keeps freed pages and
its arenas grow in 128 KiB-1 MiB steps; a few MiB were seen over these runs) and well below what
a real leak gives: the smallest per-step or per-object leak a bound catches is given with each.
"""
import gc
import os
import time

import numpy as np
import pytest

from urvm_mj import Plant, env
from urvm_mj.plant import backends

pytestmark = [pytest.mark.slow, pytest.mark.soak,
              pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc/self/statm")]
requires_native = pytest.mark.skipif(not backends.native_available()[0], reason="native plugin unavailable")
MiB = 2 ** 20


def rss():
    gc.collect()
    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def report(what, before, after, bound, record_property, seconds):
    growth = after - before
    line = (f"{what}: RSS {before / MiB:.1f} -> {after / MiB:.1f} MiB, growth {growth / MiB:+.2f} MiB "
            f"(bound {bound / MiB:.0f} MiB), {seconds:.1f} s")
    print(line)
    record_property("rss_growth_bytes", growth)
    assert growth < bound, line


def _voltages(k):
    """Slowly varying thruster commands, so the vehicle keeps moving but stays bounded."""
    return [6 * np.sin(0.01 * k), 6 * np.cos(0.013 * k), 3 * np.sin(0.007 * k), -3 * np.sin(0.007 * k)]


@requires_native
def test_a_million_native_steps(record_property):
    """10^6 steps of Plant.step(n=1000) with changing inputs. Bound 4 MiB: a leak of 4 bytes a step."""
    p = Plant(backend="native")
    for k in range(20):
        p.step(voltage=_voltages(k), tau=[0.5 * np.sin(0.1 * k), 0, 0], n=1000)
    before, t0 = rss(), time.perf_counter()
    for k in range(1000):
        s = p.step(voltage=_voltages(k), tau=[0.5 * np.sin(0.1 * k), 0.2, -0.1], n=1000)
    after = rss()
    assert p.time == pytest.approx(1020.0, rel=1e-9) and np.all(np.isfinite(s.nu))
    report("10^6 native steps", before, after, 4 * MiB, record_property, time.perf_counter() - t0)


def test_python_backend_steps(record_property):
    """10^4 Python-backend steps (~3 ms each: 10^6 would take an hour), 100 calls of n=100.
    Bound 4 MiB: a leak of 400 bytes a step (one small numpy array)."""
    p = Plant(backend="python")
    for k in range(5):
        p.step(voltage=_voltages(k), n=100)
    before, t0 = rss(), time.perf_counter()
    for k in range(100):
        s = p.step(voltage=_voltages(k), tau=[0.5 * np.sin(0.1 * k), 0.2, -0.1], n=100)
    after = rss()
    assert np.all(np.isfinite(s.nu))
    report("10^4 python-backend steps", before, after, 4 * MiB, record_property, time.perf_counter() - t0)


@pytest.mark.parametrize("backend", [pytest.param("native", marks=requires_native), "python"])
def test_plant_create_destroy(backend, record_property):
    """1000 Plants built, stepped and dropped. Bound 8 MiB: 8 KiB a Plant (an MjData of this model is
    ~100 KiB, an MjModel more: one leaked per cycle would be ~100 MiB)."""
    def cycle(k):
        p = Plant(backend=backend)
        p.step(voltage=_voltages(k), n=3)

    for k in range(50):
        cycle(k)
    before, t0 = rss(), time.perf_counter()
    for k in range(1000):
        cycle(k)
    report(f"1000 {backend} Plants", before, rss(), 8 * MiB, record_property, time.perf_counter() - t0)


def test_env_create_destroy(record_property):
    """1000 station_keeping envs loaded, reset, stepped and dropped. Bound 8 MiB: 8 KiB an env."""
    def cycle(k):
        e = env.load("station_keeping", task_kwargs={"random": k})
        e.reset()
        ts = e.step(np.zeros(e.action_spec().shape))
        assert np.all(np.isfinite(ts.observation["body_velocity"]))

    for k in range(50):
        cycle(k)
    before, t0 = rss(), time.perf_counter()
    for k in range(1000):
        cycle(k)
    report("1000 station_keeping envs", before, rss(), 8 * MiB, record_property, time.perf_counter() - t0)
