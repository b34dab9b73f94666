"""The compiled CentralizedSMC update (urvm_centralized.c) against the Python reference
(control/centralized.py): the same Command and diagnostics to 1e-9 relative at random states and
references (thesis vehicle with free DOFs, eight thrusters, an ideal wrench actuator, a CoM off the
origin, added-mass Coriolis, joint armature/damping/stiffness; with and without a known current; thrust
and torque limits active), over closed loops of the ee-tracking experiment's centralized case on both
of its vehicles, the same errors for bad input, refusals, copies and pickles, and the update latency
(printed, not asserted)."""
import copy
import pickle
import time
from dataclasses import replace

import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.control import Measurement
from urvm_mj.control.backend import NativeRefused
from urvm_mj.control.centralized import CentralizedGains, CentralizedSMC, Hold, Reference
from urvm_mj.control.compiled_keeper import available
from urvm_mj.control.redundancy import TaskPriorityReference
from urvm_mj.experiments.ee_tracking import Q0, _vehicle, default_path, fully_actuated_description
from urvm_mj.hydro import Pulse, as_current
from urvm_mj.model import URVM

pytestmark = pytest.mark.skipif(not available()[0], reason=f"native controller not built: {available()[1]}")

KEYS = ("s", "boundary_layer", "error", "demand", "thrust_cmd", "tau_cmd", "wrench_cmd", "voltage")
RTOL = 1e-9


def _close(a, b, what):
    """a = b to RTOL relative to the larger magnitude of the vector (None = None)."""
    if b is None or a is None:
        assert a is None and b is None, what
        return
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    scale = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0))
    assert np.max(np.abs(a - b), initial=0.0) <= RTOL * scale, (what, a, b)


def _same(cn, cp, a, b, what=""):
    for f in ("tau", "voltage", "thrust", "wrench"):
        _close(getattr(a, f), getattr(b, f), f"{what} Command.{f}")
    assert set(cn.last) == set(cp.last)
    for k in KEYS:
        _close(cn.last[k], cp.last[k], f"{what} last[{k!r}]")
    assert cn.last["reference"] is not None


def _pair(desc, **kw):
    cn = CentralizedSMC(desc, backend="native", **kw)
    cp = CentralizedSMC(desc, backend="python", **kw)
    assert (cn.backend, cp.backend) == ("native", "python"), cn.backend_note
    return cn, cp


def _passive(desc):
    links = tuple(replace(l, armature=0.01 * (i + 1), damping=0.3 + 0.1 * i, stiffness=0.5 * i, springref=0.1)
                  for i, l in enumerate(desc.links))
    return replace(desc, links=links)


THESIS = URVM.thesis()
CASES = {   # name: (description, CentralizedSMC keywords)
    "thesis-estimated": (THESIS.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False), {}),
    "thesis-coriolis": (THESIS, {}),
    "eight-thrusters": (fully_actuated_description().estimated(scale=1.6, added_mass_coriolis=False,
                                                               thrusters=False), {}),
    "wrench": (THESIS, {"vehicle_actuation": "wrench"}),
    # the thrust's moment about the origin reaches the free phi, theta: B_red = B_C - K B_U in full
    "com-offset": (replace(THESIS, vehicle=replace(THESIS.vehicle, com=np.array([0.02, -0.01, 0.03]))),
                   {"dofs": ("x", "y", "psi")}),
    "passive-joints": (_passive(THESIS), {}),
}


def _random_measurements(rng, n, h, count, current):
    out = []
    for k in range(count):
        cur = (rng.normal(scale=0.3, size=3), rng.normal(scale=0.2, size=3)) if current else None
        eta = np.r_[rng.normal(scale=0.01, size=3), rng.uniform(-0.02, 0.02, 3)]
        out.append(Measurement(t=0.001 * k, eta=eta, nu=rng.normal(scale=0.01, size=6),
                               q=np.array(Q0) + rng.uniform(-0.5, 0.5, n),
                               qd=rng.normal(scale=0.1, size=n), tau=np.zeros(n),
                               omega=rng.uniform(-40, 40, size=h), current=cur))
    return out


def _random_references(rng, n, count):
    return [Reference(eta=np.r_[rng.normal(scale=0.01, size=3), rng.uniform(-0.02, 0.02, 3)],
                      q=np.array(Q0) + rng.uniform(-0.5, 0.5, n), nu=rng.normal(scale=0.01, size=6),
                      qd=rng.normal(scale=0.1, size=n), nu_dot=rng.normal(scale=0.05, size=6),
                      qdd=rng.normal(scale=0.2, size=n)) for _ in range(count)]


@pytest.mark.parametrize("current", [False, True], ids=["still", "current"])
@pytest.mark.parametrize("limits", [False, True], ids=["free", "limited"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_random_states_compiled_equals_python(name, limits, current):
    desc, kw = CASES[name]
    rng = np.random.default_rng(11)
    n = len(desc.links)
    h = max(len(desc.thrusters), 1)
    refs = _random_references(rng, n, 40)
    it = iter(refs)

    def reference(t, m):
        return ref_now[0]
    ref_now = [None]
    kw = dict(kw, reference=reference)
    thrusters = kw.get("vehicle_actuation", "thrusters") == "thrusters"
    if limits:
        kw.update(torque_limit=0.5, **({"thrust_limit": 8.0} if thrusters else {}))
    cn, cp = _pair(desc, **kw)
    saturated = clipped = 0
    for m in _random_measurements(rng, n, h, 40, current):
        ref_now[0] = next(it)
        a, b = cn(m), cp(m)
        assert cn.last["reference"] is ref_now[0] and cp.last["reference"] is ref_now[0]   # recomputed
        _same(cn, cp, a, b, f"{name} t={m.t}")
        if thrusters and limits:
            saturated += np.max(np.abs(b.thrust)) >= 8.0 * (1 - 1e-12)
        clipped += np.max(np.abs(b.tau)) >= 0.5 * (1 - 1e-12)
    if limits:       # the limits and the joints' re-solve were exercised
        assert clipped > 5 and (saturated > 5 or not thrusters)


def _ee_loop(vehicle, duration, current_known):
    """The ee-tracking experiment's centralized case (its vehicle, estimate, IK, limits, its current
    pulse, here from 0.6 s to 1.4 s, known to the controllers or not); the plant steps on the compiled
    command and the Python controller, with its own IK, sees the same measurements."""
    nominal, mjcf, dofs, _, _ = _vehicle(vehicle)
    est = nominal.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    cur = as_current(Pulse((0.5, 0.3, 0.0), duration=0.8, start=0.6, ramp=0.1))
    plant = Plant(mjcf, current=cur)
    plant.set_state(q=np.asarray(Q0, dtype=float))
    path = default_path("circle", plant.end_effector())

    def make(backend):
        ik = TaskPriorityReference(est, path, dofs=dofs, vehicle_feedback=True)
        return CentralizedSMC(est, gains=CentralizedGains(), dofs=dofs, reference=ik, thrust_limit=30.0,
                              torque_limit=10.0, backend=backend)
    cn, cp = make("native"), make("python")
    saturated = 0
    for _ in range(int(round(duration / plant.timestep))):
        m = Measurement.from_plant(plant, current=plant.current if current_known else None)
        a, b = cn(m), cp(m)
        _same(cn, cp, a, b, f"{vehicle} t={m.t}")
        saturated += np.max(np.abs(a.thrust)) >= 30.0 * (1 - 1e-12)
        plant.step(tau=a.tau, voltage=a.voltage)
    return saturated


@pytest.mark.parametrize("vehicle, current_known", [("thesis", True), ("fully-actuated", True),
                                                    ("thesis", False)])
def test_ee_tracking_closed_loop_compiled_equals_python(vehicle, current_known):
    assert _ee_loop(vehicle, 2.5, current_known) > 20   # the pulse saturated the thrusters: the re-solve ran


def _errors(fn):
    try:
        fn()
    except Exception as e:      # noqa: BLE001 - the type and message are what is compared
        return type(e), str(e)
    return None


@pytest.mark.filterwarnings("ignore:overflow encountered", "ignore:invalid value encountered")
def test_bad_input_gives_the_python_errors():
    desc = THESIS.estimated()
    m = Measurement.from_plant(Plant())
    bad_q = Reference.still(np.zeros(6), np.zeros(2))
    cases = {
        "reference size": (dict(reference=lambda t, m: bad_q), m),
        "reference type": (dict(reference=lambda t, m: (0, 0)), m),
        "omega size": ({}, replace(m, omega=np.zeros(2))),
        "joints": ({}, replace(m, q=np.zeros(2), qd=np.zeros(2), tau=np.zeros(2))),
        "non-finite control": (dict(gains=CentralizedGains(bandwidth=1e308),
                                    reference=lambda t, m: Reference.still(np.ones(6), np.ones(3))), m),
        "unreachable thrust": (dict(reference=lambda t, m: Reference.still([1e3, 0, 0, 0, 0, 0],
                                                                           np.zeros(3))), m),
    }
    for what, (kw, meas) in cases.items():
        cn, cp = _pair(desc, **kw)
        en, ep = _errors(lambda: cn(meas)), _errors(lambda: cp(meas))      # noqa: B023 - called here
        assert ep is not None and en == ep, (what, en, ep)
    with pytest.raises(ValueError, match="backend must be 'native', 'python' or None"):
        CentralizedSMC(desc, backend="fast")


def test_refused_configurations_name_what_and_fall_back():
    # z is not reached by the thesis' four horizontal thrusters: pinv's least squares stays in Python
    with pytest.raises(NativeRefused, match=r"reach only 6 of the 7 controlled DOFs \['x', 'y', 'z', 'psi'"):
        CentralizedSMC(THESIS, dofs=("x", "y", "z", "psi"), backend="native")
    ctl = CentralizedSMC(THESIS, dofs=("x", "y", "z", "psi"))
    assert ctl.backend == "python" and "reach only 6" in ctl.backend_note
    assert CentralizedSMC(THESIS).backend == "native"
    # a CoM below the origin: the four thrusts' moments reach phi and theta too, so the inferred DOFs
    # are x, y, phi, theta, psi and the joints (8) for 7 inputs: over-determined, left to pinv
    low = replace(THESIS, vehicle=replace(THESIS.vehicle, com=np.array([0.0, 0.0, 0.03])))
    with pytest.raises(NativeRefused, match=r"7 inputs for 8 controlled DOFs \['x', 'y', 'phi', 'theta'"):
        CentralizedSMC(low, backend="native")
    assert CentralizedSMC(low, dofs=("x", "y", "psi"), backend="native").backend == "native"


def test_copies_and_pickles_carry_the_compiled_state():
    desc = THESIS.estimated()
    plant = Plant()
    plant.set_state(q=np.asarray(Q0))
    ctl = CentralizedSMC(desc, reference=Hold(eta=[0.2, 0, 0, 0, 0, 0.3]), thrust_limit=5.0, backend="native")
    for _ in range(50):
        c = ctl(Measurement.from_plant(plant))
        plant.step(tau=c.tau, voltage=c.voltage)
    twins = [copy.deepcopy(ctl), pickle.loads(pickle.dumps(ctl))]
    assert all(t.backend == "native" and t._native is not ctl._native for t in twins)
    for _ in range(50):
        m = Measurement.from_plant(plant)
        c = ctl(m)
        for t in twins:
            d = t(m)
            np.testing.assert_array_equal(d.voltage, c.voltage)
            np.testing.assert_array_equal(d.tau, c.tau)
        plant.step(tau=c.tau, voltage=c.voltage)
    # the Python backend copies too, and a reset native controller starts over like a new one
    assert copy.deepcopy(CentralizedSMC(desc, backend="python")).backend == "python"
    ctl.reset()
    fresh = CentralizedSMC(desc, reference=Hold(eta=[0.2, 0, 0, 0, 0, 0.3]), thrust_limit=5.0,
                           backend="native")
    m = Measurement.from_plant(plant)
    np.testing.assert_array_equal(ctl(m).voltage, fresh(m).voltage)


def test_update_latency_is_measured():
    """Per-update latency of the compiled update (timed in C) and of the Python one, over the
    measurements of a short closed loop; printed for the docs, not asserted."""
    desc = THESIS.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    plant = Plant()
    plant.set_state(q=np.asarray(Q0))
    ref = Reference.still([0.1, 0.0, 0.0, 0.0, 0.0, 0.1], np.asarray(Q0))
    cn, cp = _pair(desc, reference=lambda t, m: ref, thrust_limit=30.0, torque_limit=10.0)
    ms = []
    for _ in range(300):
        m = Measurement.from_plant(plant)
        ms.append(m)
        c = cn(m)
        plant.step(tau=c.tau, voltage=c.voltage)
    rows = np.array([cn._native.fill(m, ref).copy() for m in ms])
    ns = cn._native.bench(rows)
    assert ns.shape == (300,) and np.all(np.isfinite(ns)) and np.all(ns > 0)
    cp.reset()
    py = []
    for m in ms:
        t0 = time.perf_counter_ns()
        cp._update(m)
        py.append(time.perf_counter_ns() - t0)
    py = np.array(py, dtype=float)
    print(f"\ncentralized update latency (us): compiled median {np.median(ns) / 1e3:.1f} p99 "
          f"{np.percentile(ns, 99) / 1e3:.1f}; Python median {np.median(py) / 1e3:.1f} p99 "
          f"{np.percentile(py, 99) / 1e3:.1f}")
