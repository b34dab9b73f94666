"""The compiled controller (urvm_mj/native/src/urvm_control.c) against the Python reference.

The Python path (urvm_mj.model.aba / rnea, urvm_mj.control) is the oracle: the C code is a second
implementation of the same equations, so agreement to rounding is the check. "Relative" is
max |C - Python| / max |Python| over each quantity (a vector's scale, not its smallest entry).
"""
import copy
import json
import pickle
import zlib
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from urvm_mj import Plant
from urvm_mj.cli import main
from urvm_mj.control import AxisGains, Measurement, SMCGains, StationKeeper, ThrustUnreachable
from urvm_mj.control import compiled_keeper as cn
from urvm_mj.control.backend import NativeRefused
from urvm_mj.experiments.options import profile
from urvm_mj.hydro import Pulse
from urvm_mj.model import URVM, Data, Model, Thruster, aba, rnea
from urvm_mj.scenarios import THESIS_TORQUES
from urvm_mj.state import State
from urvm_mj.thrusters import HealeyParams, propeller_loads


@pytest.fixture(autouse=True, scope="module")
def _need_native():
    ok, why = cn.available()
    if not ok:
        from native_build import under_ci
        if under_ci():
            pytest.fail(f"compiled controller unavailable: {why}", pytrace=False)
        pytest.skip(f"compiled controller unavailable: {why}")


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _estimated():
    return URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)


def general_tree():
    """R-P-R-P with arbitrary joint axes, anchors off the origin, a branch (link 4 on link 1) and the
    vehicle CoM off its frame origin: every path of the compiled kinematics."""
    rng = np.random.default_rng(7)
    base = URVM.serial_chain(4, joint_types=["revolute", "prismatic", "revolute", "prismatic"])
    links = []
    for i, l in enumerate(base.links):
        axis = rng.normal(size=3)
        links.append(replace(l, axis=axis / np.linalg.norm(axis), anchor=rng.normal(scale=0.05, size=3),
                             parent=(1 if i == 3 else l.parent)))
    return replace(base, links=tuple(links), vehicle=replace(base.vehicle, com=(0.01, -0.02, 0.03)))


DESCRIPTIONS = {
    "thesis": lambda: URVM.thesis(),
    "thesis-estimated": lambda: _estimated(),
    "RPRP": lambda: URVM.serial_chain(4, joint_types=["revolute", "prismatic", "revolute", "prismatic"]),
    "general-tree": general_tree,
    "serial_chain(48)": lambda: URVM.serial_chain(48),
}


def random_state(rng, n):
    return State(eta=rng.normal(scale=[1, 1, 1, 0.5, 0.5, 3]), nu=rng.normal(scale=0.5, size=6),
                 q=rng.normal(size=n), qd=rng.normal(size=n))


@pytest.mark.parametrize("name", sorted(DESCRIPTIONS))
@pytest.mark.parametrize("with_current", [False, True], ids=["still", "current"])
def test_compiled_aba_equals_python_aba(name, with_current):
    """nu_dot, qdd, the coupling wrench and I0 at 200 random states, to 1e-12 relative.

    The vehicle's nu_dot of serial_chain(48) at these states (qd ~ N(0, 1) on every joint) is a small
    difference of large bias forces: |p_i| up to ~2e4 N summed into |pA_0| ~ 20 N. Its rounding floor
    is above 1e-12 of |nu_dot| for any two implementations (Python's own ABA and dense solve differ by
    1e-10 there; C and Python by up to ~1.5e-12), so for that one quantity the 1e-12 is relative to
    the scale the recursion works at, max |I0^-1| max_i |p_i|, besides |nu_dot|."""
    desc = DESCRIPTIONS[name]()
    model = Model(desc)
    data = Data(model)
    buf = cn.pack_model(model)
    n = model.n_joints
    rng = np.random.default_rng(zlib.crc32(f"{name} {with_current}".encode()))
    worst = dict.fromkeys(("nu_dot", "qdd", "coupling", "I0"), 0.0)
    for _ in range(200):
        st = random_state(rng, n)
        tau = rng.normal(scale=5.0, size=n)
        cur = (rng.normal(size=3), rng.normal(size=3)) if with_current else None
        ref = aba(model, data, st, tau=tau, current=cur)
        nu_dot, qdd, coupling, I0 = cn.aba(buf, st, tau, cur)
        for k, a, b in (("nu_dot", nu_dot, ref.nu_dot), ("qdd", qdd, ref.qdd),
                        ("coupling", coupling, ref.coupling_wrench), ("I0", I0, ref.I0)):
            if k == "nu_dot" and name == "serial_chain(48)":
                scale = max(np.max(np.abs(b)), np.max(np.abs(np.linalg.inv(ref.I0)))
                            * max(np.max(np.abs(p)) for p in data.p))
                worst[k] = max(worst[k], float(np.max(np.abs(a - b)) / scale))
            else:
                worst[k] = max(worst[k], rel(a, b))
    assert max(worst.values()) <= 1e-12, worst


@pytest.mark.parametrize("name", ["thesis-estimated", "general-tree", "serial_chain(48)"])
def test_compiled_rnea_equals_python_rnea(name):
    desc = DESCRIPTIONS[name]()
    model = Model(desc)
    data = Data(model)
    buf = cn.pack_model(model)
    n = model.n_joints
    rng = np.random.default_rng(3)
    for k in range(50):
        st = random_state(rng, n)
        nu_dot, qdd = rng.normal(size=6), rng.normal(size=n)
        cur = (rng.normal(size=3), rng.normal(size=3))
        base_only = k % 2 == 1
        ref = rnea(model, data, st, nu_dot=nu_dot, qdd=qdd, current=cur, base_only_reaction=base_only)
        w, tau, coupling = cn.rnea(buf, st, nu_dot, qdd, cur, base_only_reaction=base_only)
        assert rel(tau, ref.tau) <= 1e-12 and rel(coupling, ref.coupling_wrench) <= 1e-12
        if base_only:
            assert w is None and ref.wrench is None
        else:
            assert rel(w, ref.wrench) <= 1e-12


def test_compiled_healey_loads_equal_python_and_are_exactly_odd():
    p = HealeyParams()
    rng = np.random.default_rng(0)
    om = np.concatenate((rng.uniform(-1000, 1000, 5000), [0.0, 0.0, 0.0, 1e-300, -5.0]))
    ua = np.concatenate((rng.uniform(-3, 3, 5000), [0.0, 1.0, -1.0, 0.0, 0.0]))
    t_c, q_c = cn.propeller_loads(p, 998.0, om, ua)
    t_p, q_p = propeller_loads(p, 998.0, om, ua)
    v2 = (0.7 * p.prop_radius * om / p.gear_ratio) ** 2 + ua ** 2
    scale_t = 0.5 * 998.0 * p.tunnel_area * (p.cl_max + 2 * p.cd_max) * v2     # bounds |lift| + |drag|
    assert np.all(np.abs(t_c - t_p) <= 1e-13 * scale_t)
    assert np.all(np.abs(q_c - q_p) <= 1e-13 * 0.7 * p.prop_radius * scale_t)
    t_m, q_m = cn.propeller_loads(p, 998.0, -om, -ua)
    assert np.array_equal(t_m, -t_c) and np.array_equal(q_m, -q_c)      # the half-plane evaluation


# -- the controller in the loop ---------------------------------------------------------------------
CONFIGS = {
    "aba-rk4": dict(integrator="rk4", seconds=3.0, kw=dict(model="aba")),
    "aba-euler": dict(integrator="euler", seconds=2.0, kw=dict(model="aba")),
    "comparative-newton-euler": dict(integrator="rk4", seconds=2.0, current=True,
                                     kw=dict(model="newton-euler", gains=SMCGains.comparative(),
                                             thrust_limit=20.0)),
    "comparative-aba": dict(integrator="euler", seconds=1.0, current=True,
                            kw=dict(model="aba", gains=SMCGains.comparative(), thrust_limit=20.0)),
    "inertia-model-pinv-limits": dict(integrator="rk4", seconds=1.0, current=True,
                                      kw=dict(model="aba", inertia="model", allocation="pinv",
                                              thrust_limit=15.0, voltage_limit=20.0, period=0.002)),
    "pinv-no-limits": dict(integrator="euler", seconds=0.5, kw=dict(model="aba", allocation="pinv")),
    "newton-euler-inertia-model": dict(integrator="rk4", seconds=1.0,
                                       kw=dict(model="newton-euler", inertia="model")),
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_compiled_controller_equals_python_in_a_closed_loop(name):
    """Both controllers see the same measurements of one closed loop (driven by the Python one):
    voltages, s, f_hat and every other diagnostic agree to 1e-9 relative at every update."""
    cfg = CONFIGS[name]
    desc = _estimated()
    py = StationKeeper(desc, backend="python", **cfg["kw"])
    nat = StationKeeper(desc, backend="native", **cfg["kw"])
    assert py.backend == "python" and nat.backend == "native"
    cur = Pulse((1.0, 1.0, 0.0), duration=0.2, ramp=0.05) if cfg.get("current") else None
    plant = Plant(integrator=cfg["integrator"], current=cur)
    tau = profile(THESIS_TORQUES)
    worst = {}
    steps = int(round(cfg["seconds"] / plant.timestep))
    for _ in range(steps):
        t = plant.time
        m = Measurement.from_plant(plant, tau=tau(t), current=plant.current)
        v_py, v_nat = py(m), nat(m)
        assert set(nat.last) == set(py.last)
        for key, val in py.last.items():
            worst[key] = max(worst.get(key, 0.0), rel(nat.last[key], val))
        worst["returned"] = max(worst.get("returned", 0.0), rel(v_nat, v_py))
        plant.step(tau=tau(t), voltage=v_py)
    assert max(worst.values()) <= 1e-9, worst
    assert np.all(np.isfinite(plant.state.eta))


def test_native_closed_loop_tracks_the_python_closed_loop():
    """Two independent loops, each plant driven by its own controller: the states stay together."""
    desc = _estimated()
    tau = profile(THESIS_TORQUES)
    states = {}
    for backend in ("python", "native"):
        keeper = StationKeeper(desc, backend=backend)
        plant = Plant(integrator="rk4")
        for _ in range(1500):
            t = plant.time
            plant.step(tau=tau(t), voltage=keeper(Measurement.from_plant(plant, tau=tau(t))))
        s = plant.state
        states[backend] = np.concatenate((s.eta, s.nu, s.q, s.qd, s.omega))
    assert rel(states["native"], states["python"]) <= 1e-9


def test_reset_and_hold_are_the_python_ones():
    desc = _estimated()
    py, nat = (StationKeeper(desc, backend=b, period=0.005) for b in ("python", "native"))
    plant = Plant()
    for _ in range(2):
        for k in range(12):
            m = Measurement(t=k * 0.001, eta=plant.state.eta + 0.01 * k, nu=plant.state.nu, q=plant.state.q,
                            qd=plant.state.qd, tau=[1.0, 0, 0], omega=np.zeros(4))
            a, b = py(m), nat(m)
            assert rel(b, a) <= 1e-12 and rel(nat.last["s"], py.last["s"]) <= 1e-12
            assert nat.target is not None and np.array_equal(nat.target, py.target) and nat._t0 == py._t0
        py.reset()
        nat.reset()
        assert nat.last == {} and nat.target is None


def test_setting_or_editing_the_target_works_as_on_the_python_path():
    py, nat = _both()
    plant = Plant()
    m = lambda k: Measurement(t=k * 0.001, eta=plant.state.eta + 0.01 * k, nu=plant.state.nu,  # noqa: E731
                              q=plant.state.q, qd=plant.state.qd, tau=np.zeros(3), omega=np.zeros(4))
    for k in range(30):
        if k == 5:
            for kp in (py, nat):
                kp.target = np.array([0.3, -0.2, 0.0, 0.0, 0.0, 0.5])      # a new target
        if k == 12:
            for kp in (py, nat):
                kp.target[5] = -1.0                                         # edited in place
        if k == 20:
            for kp in (py, nat):
                kp.reset()
        a, b = py(m(k)), nat(m(k))
        assert rel(b, a) <= 1e-12 and rel(nat.last["error_body"], py.last["error_body"]) <= 1e-12
        assert np.array_equal(nat.target, py.target)
    with np.errstate(all="ignore"):
        py.target = nat.target = np.full(6, np.nan)
        assert _raised(nat, m(31)) == _raised(py, m(31))


def test_copies_and_pickles_continue_bit_identically():
    """A copy (or pickle) taken mid-run carries the compiled controller's state: hold, observer, target."""
    tau = profile(THESIS_TORQUES)
    plant = Plant()
    keeper = StationKeeper(_estimated(), backend="native", period=0.003)
    ms = []
    for _ in range(80):
        t = plant.time
        ms.append(Measurement.from_plant(plant, tau=tau(t)))
        plant.step(tau=tau(t), voltage=keeper(ms[-1]) if len(ms) <= 50 else None)
    keeper = StationKeeper(_estimated(), backend="native", period=0.003)
    for m in ms[:50]:
        keeper(m)
    clones = [copy.deepcopy(keeper), pickle.loads(pickle.dumps(keeper))]
    assert all(c.backend == "native" and c._native is not keeper._native for c in clones)
    for m in ms[50:]:
        v = keeper(m)
        for c in clones:
            assert np.array_equal(c(m), v)
            assert np.array_equal(c.last["ua_est"], keeper.last["ua_est"])
            assert np.array_equal(c.target, keeper.target)


# -- errors -----------------------------------------------------------------------------------------
def _both(**kw):
    desc = kw.pop("desc", None) or _estimated()
    return [StationKeeper(desc, backend=b, **kw) for b in ("python", "native")]


def _raised(keeper, m):
    with pytest.raises(Exception) as info:
        keeper(m)
    return type(info.value), str(info.value)


def test_wrong_shapes_raise_the_python_errors():
    m0 = Measurement.from_plant(Plant(), tau=np.zeros(3))
    bad_q = Measurement(t=0.0, eta=m0.eta, nu=m0.nu, q=np.zeros(2), qd=np.zeros(2), tau=np.zeros(2),
                        omega=m0.omega)
    bad_omega = Measurement(t=0.0, eta=m0.eta, nu=m0.nu, q=m0.q, qd=m0.qd, tau=m0.tau, omega=np.zeros(3))
    for m in (bad_q, bad_omega):
        py, nat = _both()
        e_py, e_nat = _raised(py, m), _raised(nat, m)
        assert e_nat == e_py
        assert nat(m0) is not None and nat.last["voltage"].shape == (4,)   # still usable afterwards


@pytest.mark.parametrize("thing", [None, 5, State(q=np.zeros(3), qd=np.zeros(3))],
                         ids=["None", "int", "State"])
def test_not_a_measurement_raises_the_python_error(thing):
    py, nat = _both()
    assert _raised(nat, thing) == _raised(py, thing)


def test_nan_measurement_is_refused_before_any_controller():
    m0 = Measurement.from_plant(Plant(), tau=np.zeros(3))
    with pytest.raises(ValueError, match=r"Measurement\.nu is not finite"):
        Measurement(t=0.0, eta=m0.eta, nu=[np.nan, 0, 0, 0, 0, 0], q=m0.q, qd=m0.qd, tau=m0.tau,
                    omega=m0.omega)


@pytest.mark.parametrize("nu", [[1e200, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1e160], [1e5, 1e5, 0, 0, 0, 1e4]],
                         ids=["overflow-surge", "overflow-yaw", "huge"])
def test_diverged_states_raise_the_python_errors(nu):
    py, nat = _both()
    with np.errstate(all="ignore"):     # the Python path overflows on its way to the error
        m = Measurement(t=0.0, eta=np.zeros(6), nu=nu, q=np.zeros(3), qd=np.zeros(3), tau=np.zeros(3),
                        omega=np.zeros(4))
        e_py, e_nat = _raised(py, m), _raised(nat, m)
    assert e_nat == e_py and issubclass(e_py[0], ValueError)


def test_a_huge_time_gap_is_an_error_not_a_hang_or_a_crash():
    """The Python observer would integrate 1e15 RK4 steps; the compiled one refuses by name."""
    keeper = StationKeeper(_estimated(), backend="native")
    m0 = Measurement.from_plant(Plant(), tau=np.zeros(3))
    keeper(m0)
    far = Measurement(t=1e12, eta=m0.eta, nu=m0.nu, q=m0.q, qd=m0.qd, tau=m0.tau, omega=m0.omega)
    with pytest.raises(ValueError, match="too long to integrate the u_a observer"):
        keeper(far)
    keeper.reset()
    assert keeper(far).shape == (4,)


def test_unreachable_thrust_raises_the_same_error_and_state():
    gains = SMCGains.thesis().replace(reaching_gain=1e5)
    py, nat = _both(gains=gains, target=np.array([5.0, 0, 0, 0, 0, 0]))
    m = Measurement.from_plant(Plant(), tau=np.zeros(3))
    e_py, e_nat = _raised(py, m), _raised(nat, m)
    assert e_py[0] is ThrustUnreachable and e_nat[0] is ThrustUnreachable
    assert e_nat == e_py


def test_what_the_compiled_path_cannot_take_is_refused_by_name():
    th = URVM.thesis()
    many = tuple(Thruster(name=f"t{i}", position=(0.1 * np.cos(i), 0.1 * np.sin(i), 0.0),
                          direction=(np.cos(0.3 * i), np.sin(0.3 * i), 0.0)) for i in range(17))
    layout = replace(th, thrusters=many)
    with pytest.raises(NativeRefused, match="17 thrusters"):
        StationKeeper(_estimated(), layout=layout, allocation="pinv", backend="native")
    k = StationKeeper(_estimated(), layout=layout, allocation="pinv")     # default: the Python path, and why
    assert k.backend == "python" and "17 thrusters" in k.backend_note
    with pytest.raises(ValueError, match="backend must be"):
        StationKeeper(_estimated(), backend="fortran")


def test_native_is_the_default_when_built():
    assert StationKeeper(_estimated()).backend == "native"


def test_bench_control_reports_latency_and_closed_loop(capsys):
    args = ["--updates", "30", "--python-updates", "10", "--steps", "5", "--repeats", "1", "--json"]
    assert main(["bench", "control", *args]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert set(rep["latency"]) == {"python", "native", "native C", "native C newton-euler"}
    assert rep["latency"]["native C"]["updates"] == 30 and rep["latency"]["python"]["updates"] == 10
    assert all(r["median_us"] > 0 and r["p99_us"] >= r["median_us"] for r in rep["latency"].values())
    assert set(rep["closed_loop"]) == {"aba rk4", "aba euler", "newton-euler rk4"}
    with pytest.raises(SystemExit):
        main(["bench", "control", "--updates", "0"])


# -- property: any configuration, the same answer ----------------------------------------------------
def _all_dof_gains():
    g = SMCGains.thesis()
    for d, (lo, hi) in (("z", (36.0, 44.44)), ("phi", (1.0, 1.4)), ("theta", (1.0, 1.4))):
        g = g.with_axis(d, AxisGains(lo, hi))
    return g


@settings(max_examples=40, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(dofs=st.lists(st.sampled_from(("x", "y", "z", "phi", "theta", "psi")), min_size=1, max_size=6,
                     unique=True),
       model=st.sampled_from(("aba", "newton-euler")), allocation=st.sampled_from(("even", "pinv")),
       inertia=st.sampled_from(("gains", "model")), thrust_limit=st.sampled_from((None, 8.0, 40.0)),
       voltage_limit=st.sampled_from((None, 12.0)), period=st.sampled_from((0.001, 0.0025)),
       known=st.booleans(), seed=st.integers(0, 2**31 - 1))
def test_any_configuration_gives_the_python_answer(dofs, model, allocation, inertia, thrust_limit,
                                                     voltage_limit, period, known, seed):
    kw = dict(gains=_all_dof_gains(), dofs=tuple(dofs), model=model, allocation=allocation, inertia=inertia,
              thrust_limit=thrust_limit, voltage_limit=voltage_limit, period=period)
    py, nat = _both(**kw)
    rng = np.random.default_rng(seed)
    t = 0.0
    for _ in range(6):
        cur = (rng.normal(size=3), rng.normal(size=3)) if known else None
        m = Measurement(t=t, eta=rng.normal(scale=0.3, size=6), nu=rng.normal(scale=0.3, size=6),
                        q=rng.normal(size=3), qd=rng.normal(size=3), tau=rng.normal(size=3),
                        omega=rng.normal(scale=50.0, size=4), current=cur)
        t += float(rng.uniform(0.0, 0.004))
        try:
            v_py = py(m)
        except Exception as e:        # the same error, then both are done
            assert _raised(nat, m) == (type(e), str(e))
            return
        v_nat = nat(m)
        assert rel(v_nat, v_py) <= 1e-9
        for key, val in py.last.items():
            assert rel(nat.last[key], val) <= 1e-9, key
