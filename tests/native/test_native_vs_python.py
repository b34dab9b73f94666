"""The native plugin against its oracle, the Python layer (urvm_mj/plant/layer.py).

Two implementations of the same equations by different code paths (C with MuJoCo's cdof/cdof_dot
kinematics and closed-form trigonometry, numpy with mj_jacBody/mj_jacDot): agreement to rounding
says each term of the C layer is the thesis' law as the reference implements it.
"""
import numpy as np
import pytest
from native_helpers import requires_native

from urvm_mj import Plant
from urvm_mj.hydro import Pulse, Step

pytestmark = requires_native

TERMS = ("added_mass", "drag", "buoyancy", "thrusters")


def _random_inputs(rng, p):
    state = dict(eta=rng.normal(size=6) * 0.5 if not p.fixed_base else np.zeros(6),
                 nu=rng.normal(size=6) if not p.fixed_base else np.zeros(6),
                 q=rng.normal(size=p.n_joints), qd=2 * rng.normal(size=p.n_joints),
                 omega=60 * rng.normal(size=p.n_thrusters), ua=0.5 * rng.normal(size=p.n_thrusters),
                 t=rng.uniform(0.0, 3.0))
    current = Step(tuple(0.5 * rng.normal(size=3)), start=1.0, ramp=1.5)   # a_f != 0 on [1, 2.5]
    inputs = dict(tau=rng.normal(size=p.n_joints), voltage=10 * rng.normal(size=p.n_thrusters),
                  wrench=5 * rng.normal(size=6))
    return state, current, inputs


def _derivatives(p, state, current, inputs):
    p.set_current(current)
    p.set_state(**state)
    a = p.accelerations(**inputs)
    return np.concatenate((a.nu_dot, a.qdd, a.omega_dot, a.ua_dot, p.thrust()))


def _worst(pn, pp, rng, n):
    worst = 0.0
    for _ in range(n):
        state, current, inputs = _random_inputs(rng, pn)
        xn = _derivatives(pn, state, current, inputs)
        xp = _derivatives(pp, state, current, inputs)
        worst = max(worst, np.max(np.abs(xn - xp) / (1.0 + np.abs(xp))))
    return worst


@pytest.mark.parametrize("fixed_base", [False, True])
def test_accelerations_agree_at_random_states(fixed_base):
    rng = np.random.default_rng(11)
    pn = Plant(backend="native", fixed_base=fixed_base)
    pp = Plant(backend="python", fixed_base=fixed_base)
    assert pn.backend == "native" and pp.backend == "python"
    assert _worst(pn, pp, rng, 25) < 1e-12


@pytest.mark.parametrize("term", TERMS)
def test_each_term_alone_agrees(term):
    """One term at a time, so a wrong term cannot hide behind a large other one."""
    rng = np.random.default_rng(3)
    flags = {t: (t == term) for t in TERMS}
    pn = Plant(backend="native", **flags)
    pp = Plant(backend="python", **flags)
    assert _worst(pn, pp, rng, 8) < 1e-12


def test_callable_current_trajectory_agrees():
    """A current the plugin cannot encode (any fn(t)) is called back from C on the Plant's data."""
    def swirl(t):
        return (np.array([0.3 * np.sin(2 * t), 0.2 * np.cos(3 * t), 0.05]),
                np.array([0.6 * np.cos(2 * t), -0.6 * np.sin(3 * t), 0.0]))
    out = []
    for backend in ("native", "python"):
        p = Plant(backend=backend, integrator="rk4", current=swirl)
        p.set_state(nu=[0.2, -0.1, 0.05, 0.1, -0.1, 0.3], qd=[0.5, -0.5, 0.2])
        s = p.step(tau=[0.5, -0.2, 0.1], voltage=[4, 4, -3, 3], n=300)
        out.append(np.concatenate((s.eta, s.nu, s.q, s.qd, s.omega, s.ua)))
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("integrator", ["euler", "rk4", "implicitfast"])
def test_short_trajectories_agree_for_every_integrator(integrator):
    out = []
    for backend in ("native", "python"):
        p = Plant(backend=backend, integrator=integrator,
                  current=Pulse((0.5, 0.3, 0.1), duration=0.2, start=0.05, ramp=0.05))
        s = p.step(tau=[2.5, 0.5, -0.3], voltage=[5, 5, 2, -2], wrench=[1, 2, 3, 0.1, 0.2, 0.3], n=300)
        out.append(np.concatenate((s.eta, s.nu, s.q, s.qd, s.omega, s.ua)))
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12)


def _series_diff(a, b, names):
    return max(float(np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))) for k in names)


@pytest.mark.slow
def test_mobile_base_10s_agrees(monkeypatch):
    """The thesis' 5.3.3 run (pilot torques, vehicle released, RK4, 1 ms) on both backends."""
    from urvm_mj.experiments import mobile_base
    from urvm_mj.plant import backends
    res = {}
    for backend in ("native", "python"):
        monkeypatch.setenv(backends.ENV, backend)
        res[backend] = mobile_base(duration=10.0, record_every=100, progress=False)
    names = ("eta", "nu", "q", "qd", "ee", "coupling_wrench")
    for case in ("ideal", "released"):
        a, b = res["native"].case(case), res["python"].case(case)
        assert a["t"][-1] == pytest.approx(10.0)
        assert _series_diff(a, b, names) < 1e-10, case


@pytest.mark.slow
def test_station_keeping_agrees(monkeypatch):
    """Closed loop: sliding-mode station keeping (6.4) with thrusters, 2 s."""
    from urvm_mj.experiments.station_keeping import simulate
    from urvm_mj.plant import backends
    res = {}
    for backend in ("native", "python"):
        monkeypatch.setenv(backends.ENV, backend)
        res[backend] = simulate(duration=2.0, cases=("controlled",), record_every=50, progress=False)
    a, b = res["native"].case("controlled"), res["python"].case("controlled")
    assert _series_diff(a, b, ("eta", "nu", "q", "qd", "omega", "ua", "thrust")) < 1e-10


def test_full_added_mass_matrix_agrees():
    """A full (36-number) symmetric positive-definite M_A with couplings, on vehicle and link 2."""
    from urvm_mj.batch import with_annotation
    rng = np.random.default_rng(5)
    A = rng.normal(size=(6, 6))
    MA = A @ A.T + np.diag([16.5, 18.0, 115.8, 2.65, 3.44, 0.25])
    B = rng.normal(size=(6, 6)) * 0.05
    ML = B @ B.T + np.diag([0.01, 0.1078, 0.1078, 0.001, 0.0017, 0.0017])
    spec = with_annotation(None, "urvm:vehicle:added_mass", MA.ravel())
    spec = with_annotation(spec, "urvm:link2:added_mass", ML.ravel())
    pn, pp = Plant(spec, backend="native"), Plant(spec, backend="python")
    np.testing.assert_allclose(pn.hydro.bodies[0].added_mass, MA)
    assert _worst(pn, pp, np.random.default_rng(9), 10) < 1e-12


def test_vehicle_without_arm_agrees():
    """A lone free body: MuJoCo 4 would reduce its mass-matrix pattern to the diagonal; the Plant
    keeps the full pattern (model_io.keep_full_mass_matrix) and both layers agree on it."""
    from urvm_mj.plant.model_io import load_spec
    spec, _ = load_spec(None)
    spec.delete(spec.body("link1"))
    for n in list(spec.numerics):
        if n.name.startswith("urvm:link"):
            spec.delete(n)
    pn, pp = Plant(spec, backend="native"), Plant(spec, backend="python")
    assert pn.model.nM > pn.model.nv           # the full 6x6 pattern, not MuJoCo's diagonal one
    assert _worst(pn, pp, np.random.default_rng(21), 10) < 1e-12
