"""The BlueROV2 Heavy + Reach Alpha 5 (mjcf/bluerov2-heavy-alpha5.xml): the Hinsdale vehicle and arm
with 8 T200 thrusters, as a first-class vehicle. The file is what its generator gives from the
validated thrusters-off file; the plant equals the controller's model; each T200 gives the fitted
bollard thrust and rise time when the plant integrates it; the sliding-mode station keeper holds the
vehicle while the arm moves; one episode of each station-keeping dm_env task runs."""
import importlib
from pathlib import Path

import numpy as np
import pytest
from file_modules import load

import urvm_mj
from urvm_mj import env
from urvm_mj.control import SMCGains
from urvm_mj.control.smc import DOFS
from urvm_mj.env.limits import VOLTAGE_LIMIT, steady_thrust
from urvm_mj.model import URVM, ArticulatedBodyModel
from urvm_mj.resources import mjcf_path
from urvm_mj.scenarios import SinusoidTorque
from urvm_mj.thrusters import propeller_loads

station_keeping = importlib.import_module("urvm_mj.experiments.station_keeping")

HEAVY = mjcf_path("bluerov2-heavy-alpha5.xml")
BASE = mjcf_path("bluerov2-alpha5.xml")
HERE = Path(__file__).resolve().parent
DATA = Path(urvm_mj.__file__).resolve().parent / "data" / "hinsdale-2023"
KGF = 9.81


derive = load(DATA / "derive_mjcf.py", "derive_mjcf_heavy")
helpers = load(HERE.parent / "model" / "model_helpers.py", "model_helpers_bluerov2_heavy")

# The pilot (docs/platform.md, "BlueROV2 Heavy"): small zero-mean torques for the Alpha 5's light
# joints (link inertias 1e-4..5e-3 kg m^2); with gravity in the water the arm then swings over
# ~2-6 rad per joint in 5 s. The thesis' 2.5 N m would spin the wrist at hundreds of rad/s.
PILOT = SinusoidTorque(amplitude=(0.02, 0.4, 0.04, 0.0005), frequency=(0.25, 0.3, 0.4, 0.5))
LAM, PHI = 3.14, 0.02     # the thesis' (E.4)


@pytest.fixture(scope="module")
def desc():
    return URVM.from_mjcf(HEAVY)


def estimate(desc):
    return desc.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)


def heavy_gains(desc):
    """SMCGains for this vehicle from its model (``SMCGains.from_model``): the articulated-body
    inertia bounds over random arm poses of the true and the estimated description, widened by 10 %;
    lambda, eta, F and Phi as in the thesis (E.4)."""
    return SMCGains.from_model((desc, estimate(desc)), lam=LAM, boundary_layer=PHI)


def test_file_is_the_generated_one_and_parses(desc):
    # one source of truth: the heavy file is bluerov2-alpha5.xml plus the generator's thrusters
    assert Path(HEAVY).read_text() == derive.heavy_xml(Path(BASE).read_text())
    base = URVM.from_mjcf(BASE)
    assert [l.name for l in desc.links] == [l.name for l in base.links]
    assert desc.vehicle.mass == base.vehicle.mass and desc.density == base.density
    assert desc.n_thrusters == 8
    L = urvm_mj.Plant(HEAVY).thruster_map()
    assert np.linalg.matrix_rank(L) == 6                       # every DOF actuated
    np.testing.assert_allclose(desc.thruster_map(), L, atol=1e-12)
    # horizontal thrusters in the x-y plane at 45 deg, vertical ones along z
    horizontal = np.vstack([np.full((2, 4), np.sqrt(0.5)), np.zeros((1, 4))])
    np.testing.assert_allclose(np.abs(L[:3, :4]), horizontal, atol=1e-9)
    np.testing.assert_allclose(L[:3, 4:], np.vstack([np.zeros((2, 4)), np.ones((1, 4))]), atol=1e-9)


def test_plant_matches_the_controller_model_at_random_states(desc):
    model = ArticulatedBodyModel(desc)
    helpers.assert_model_matches_plant(model, helpers.make_plant(HEAVY), np.random.default_rng(17), 40,
                                       ("nu_dot", "qdd", "omega_dot", "ua_dot"), 1e-8)


def test_t200_bollard_thrust_and_rise_time_in_the_plant():
    """The welded plant integrates every thruster at +-16 V from rest: the steady thrust is the fitted
    figure (the mean of Blue Robotics' 5.1 kgf forward / 4.1 kgf reverse, the Healey law being odd),
    and it reaches 63.2 % of it after the fitted 0.15 s. Three routes agree: MuJoCo's RK4 integration
    of the actuator states, the closed-form steady state of env.limits and the generator's own."""
    target = derive.T200_THRUST
    assert target == pytest.approx(4.6 * KGF)
    assert 4.1 * KGF < target < 5.1 * KGF
    volts = np.array([16.0, -16.0, 16.0, -16.0, 16.0, -16.0, 16.0, -16.0])
    p = urvm_mj.Plant(HEAVY, fixed_base=True)
    prm = p.hydro.thrusters[0].params
    assert all(th.params == prm for th in p.hydro.thrusters)

    def thrust():   # the Healey law (eq 4.39) of the plant's integrated state
        return propeller_loads(prm, p.hydro.density, p.state.omega, p.state.ua)[0]
    t, rising = [], []
    for _ in range(300):
        p.step(voltage=volts)
        t.append(p.time)
        rising.append(thrust())
    p.step(voltage=volts, n=2200)
    settled = thrust()
    p.step(voltage=volts, n=500)
    np.testing.assert_allclose(thrust(), np.sign(volts) * target, rtol=1e-6)
    np.testing.assert_allclose(thrust(), settled, rtol=1e-6)      # settled: < 1e-6 in the last 0.5 s
    rising = np.array(rising)
    for params in {th.params for th in p.hydro.thrusters}:
        assert steady_thrust(params, p.hydro.density, 16.0) == pytest.approx(target, rel=1e-9)
        assert derive.bollard_steady(params, -16.0)[2] == pytest.approx(-target, rel=1e-9)
    for j in range(8):
        rise = t[int(np.argmax(np.abs(rising[:, j]) >= 0.632 * target))]   # first step past 63.2 %
        assert derive.T200_TIME_CONSTANT <= rise <= derive.T200_TIME_CONSTANT + 0.001 + 1e-9   # one step


@pytest.fixture(scope="module")
def station_keeping_run(desc):
    return station_keeping.simulate(tau=PILOT, duration=5.0, mjcf=HEAVY, desc=estimate(desc),
                                    gains=heavy_gains(desc), dofs=DOFS, allocation="pinv",
                                    voltage_limit=derive.T200_VOLTAGE, progress=False)


def test_station_keeping_holds_the_vehicle_while_the_arm_moves(station_keeping_run):
    """Six DOFs on all 8 thrusters at <= 16 V. The run starts at s = 0; while the law is not
    saturated, |s| <= Phi bounds the error by Phi / lambda (eq 6.12), 6.4 mm or 0.36 deg: the bound
    asserted. The released vehicle (thrusters off, the same pilot) moves much more."""
    r = station_keeping_run
    fixed = r.cases["fixed"]
    assert np.all(np.ptp(fixed["q"], axis=0) > 1.0)                      # the arm moves
    assert np.max(np.abs(fixed["qd"])) < 30.0
    err_c = np.max(np.abs(r.cases["controlled"]["error_body"]), axis=0)
    err_r = np.max(np.abs(r.cases["released"]["error_body"]), axis=0)
    assert np.all(err_c <= PHI / LAM), err_c
    for j, d in enumerate(DOFS):
        assert r.metrics[f"max_abs_error_{d}_controlled"] == pytest.approx(err_c[j])
    # measured: controlled <= 0.06 mm and 0.22 deg; released 5-15 mm and 7-18 deg (docs/platform.md)
    for j in range(6):
        assert err_r[j] > 20 * err_c[j], (DOFS[j], err_r[j], err_c[j])
    assert err_r[3] > np.radians(5) and err_r[4] > np.radians(5)
    v = r.cases["controlled"]["voltage"]
    assert np.all(np.abs(v) <= derive.T200_VOLTAGE + 1e-12)


@pytest.mark.parametrize("task", ["station_keeping", "station_keeping_wrench"])
def test_env_episode_runs(task, desc):
    kw = {"plant": urvm_mj.Plant(HEAVY), "pilot": PILOT}
    if task == "station_keeping_wrench":
        kw.update(model=estimate(desc), allocation="pinv")
    e = env.load(task, task_kwargs=kw, environment_kwargs={"time_limit": 1.0})
    spec = e.action_spec()
    if task == "station_keeping":
        assert spec.shape == (8,) and np.all(spec.maximum == VOLTAGE_LIMIT)
        action = np.zeros(8)
    else:
        # X, Y, N within what the four horizontal T200s can give at the limit (X, Y: 4 T cos 45)
        t_max = steady_thrust(urvm_mj.Plant(HEAVY).hydro.thrusters[0].params, 997.0, VOLTAGE_LIMIT)
        assert spec.shape == (3,) and np.all(spec.maximum > 0)
        assert np.all(spec.maximum[:2] <= 4 * t_max * np.sqrt(0.5) + 1e-9)
        action = np.array([0.5 * spec.maximum[0], 0.0, 0.0])
    ts = e.reset()
    n = 0
    while not ts.last():
        ts = e.step(action)
        n += 1
        assert np.isfinite(ts.reward)
    assert n == round(1.0 / e.control_timestep())
    for k, v in ts.observation.items():
        assert np.all(np.isfinite(v)), k
    assert np.ptp(ts.observation["joint_positions"]) > 0 or np.any(ts.observation["joint_velocities"] != 0)
    if task == "station_keeping_wrench":
        assert ts.observation["body_velocity"][0] > 0.01      # the commanded surge force pushes it forward
