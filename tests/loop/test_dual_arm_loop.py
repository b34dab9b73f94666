"""Station keeping on the two-arm vehicles with both arms moving: the thesis URVM of
``mjcf/urvm-dual.xml`` (thesis 3.7; the thesis' pilot on joint 1 of each arm, 2.5 N m until t = 2 s,
then 0.01 N m, so the two arms' reactions add on the vehicle) and the BlueROV2 Heavy with two Alpha 5s
(``mjcf/bluerov2-heavy-dual-alpha5.xml``; six DOFs on 8 thrusters). The keepers' models read the same
files (their ABA runs on the branched tree); the compiled loop equals the Python reference loop bit for
bit, as on one arm."""
from pathlib import Path

import mujoco
import numpy as np
import pytest

import urvm_mj
from urvm_mj.control import Measurement, SMCGains, StationKeeper
from urvm_mj.control.centralized import CentralizedGains, CentralizedSMC
from urvm_mj.control.redundancy import Circle, TaskPriorityReference, path_point
from urvm_mj.control.smc import DOFS
from urvm_mj.loop.closed_loop import closed_loop
from urvm_mj.model import URVM
from urvm_mj.resources import mjcf_path
from urvm_mj.scenarios import PiecewiseTorque, SinusoidTorque

MJCF = str(Path(__file__).resolve().parents[2] / "mjcf" / "urvm-dual.xml")
BOTH_ARMS = PiecewiseTorque(breaks=(2.0,), taus=((2.5, 0, 0, 2.5, 0, 0), (0.01, 0, 0, 0.01, 0, 0)))


def _run(keep, backend):
    plant = urvm_mj.Plant(MJCF)
    keeper = StationKeeper(URVM.from_mjcf(MJCF)) if keep else None
    out = closed_loop(plant, 5.0, BOTH_ARMS, keeper=keeper, backend=backend, series="state")
    area = np.trapezoid(np.abs(out["eta"][:, [0, 1, 5]]), out["t"], axis=0)   # x, y, psi
    return out, area


@pytest.fixture(scope="module")
def runs():
    return {(keep, be): _run(keep, be) for keep in (False, True) for be in ("native", "python")
            if be == "python" or urvm_mj.native.available()}


def test_the_keeper_holds_the_station_while_both_arms_swing(runs):
    be = "native" if (True, "native") in runs else "python"
    (_, free), (kept, held) = runs[(False, be)], runs[(True, be)]
    assert np.all(held < 0.01 * free), (held, free)   # measured: ~2.4e-5, 4.7e-4, 1.0e-3 of free
    assert np.abs(kept["q"][-1, [0, 3]]).min() > 1.0  # both arms did swing (rad)


@pytest.mark.parametrize("keep", [False, True])
def test_the_compiled_loop_equals_the_python_loop_on_two_arms(runs, keep):
    if (keep, "native") not in runs:
        pytest.skip("the native library is not built")
    a, b = runs[(keep, "native")][0], runs[(keep, "python")][0]
    for name in ("eta", "nu", "q", "qd", "voltage"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


# -- the BlueROV2 Heavy with two Alpha 5s -----------------------------------------------------------
DUAL_HEAVY = mjcf_path("bluerov2-heavy-dual-alpha5.xml")
T200_VOLTAGE = 16.0
# the single-arm Heavy tests' pilot on each arm (docs/platform.md), the port arm at other frequencies
HEAVY_PILOT = SinusoidTorque(amplitude=(0.02, 0.4, 0.04, 0.0005) * 2,
                             frequency=(0.25, 0.3, 0.4, 0.5, 0.27, 0.33, 0.45, 0.55))


@pytest.fixture(scope="module")
def heavy_runs():
    desc = URVM.from_mjcf(DUAL_HEAVY)
    est = desc.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    gains = SMCGains.from_model((desc, est), lam=3.14, boundary_layer=0.02)
    out = {}
    for keep in (True, False):
        for be in ("native", "python"):
            if be == "native" and not urvm_mj.native.available():
                continue
            keeper = (StationKeeper(est, gains=gains, dofs=DOFS, allocation="pinv", layout=desc,
                                    voltage_limit=T200_VOLTAGE) if keep else None)
            out[keep, be] = closed_loop(urvm_mj.Plant(DUAL_HEAVY), 5.0, HEAVY_PILOT, keeper=keeper,
                                        series="state", backend=be)
    return out


def test_the_heavy_holds_six_dofs_while_both_alpha_5s_move(heavy_runs):
    """As the single-arm Heavy's test: while the law is not saturated |s| <= Phi bounds the error by
    Phi / lambda (6.4 mm, 0.36 deg); the released vehicle (thrusters off) moves far more. As
    generated the vehicle is 1.4 N heavy in water (the second arm's wet weight exceeds the single
    Heavy's 6.9 N reserve): released, it sinks."""
    be = "native" if (True, "native") in heavy_runs else "python"
    held = np.abs(heavy_runs[True, be]["error_body"]).max(axis=0)
    free = np.abs(heavy_runs[False, be]["error_body"]).max(axis=0)
    assert np.all(held <= 0.02 / 3.14), held        # measured: <= 0.33 mm and 0.35 deg
    assert np.all(free > 20 * held), (free, held)
    assert heavy_runs[False, be]["eta"][-1, 2] > 1.0        # sinks over 1 m in 5 s (z down)
    assert np.all(np.abs(heavy_runs[True, be]["voltage"]) <= T200_VOLTAGE + 1e-12)
    assert np.abs(heavy_runs[True, be]["q"]).max(axis=0).min() > 0.5   # every joint of both arms moved


@pytest.mark.parametrize("keep", [True, False])
def test_the_compiled_loop_equals_the_python_loop_on_two_alpha_5s(heavy_runs, keep):
    if (keep, "native") not in heavy_runs:
        pytest.skip("the native library is not built")
    for name in ("eta", "nu", "q", "qd", "voltage"):
        np.testing.assert_array_equal(heavy_runs[keep, "native"][name], heavy_runs[keep, "python"][name],
                                      err_msg=name)


# -- an end-effector task per arm: the centralized controller (App. F) on the thesis dual-arm vehicle ---
def test_the_centralized_controller_tracks_a_circle_with_each_end_effector():
    """CentralizedSMC (vehicle x, y, psi and the six joints) tracking the task-priority reference of
    two end-effector tasks, the port arm's first (``TaskPriorityReference(end_effectors=...)``): each
    tip goes round a 5 cm circle in 3 s, the two circles mirror images. Measured: 1.08 mm RMS on
    each arm, 1.9 mm at most; by the symmetry the vehicle does not move sideways or turn."""
    desc = URVM.from_mjcf(MJCF)
    est = desc.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    plant = urvm_mj.Plant(MJCF)
    plant.set_state(q=(0.3, 0.6, -1.2, -0.3, 0.6, -1.2))
    sites = [mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_end_effector")
             for side in ("port", "stbd")]
    start = [plant.data.site_xpos[s].copy() for s in sites]
    paths = [Circle(center=tuple(start[0] - (0.05, 0, 0)), radius=0.05, period=3.0),
             Circle(center=tuple(start[1] - (0.05, 0, 0)), radius=0.05, period=3.0, normal=(0, 0, -1.0))]
    tips = [("port_link3", (0.298, 0, 0)), ("stbd_link3", (0.298, 0, 0))]
    ik = TaskPriorityReference(est, paths, dofs=("x", "y", "psi"), vehicle_feedback=True,
                               end_effectors=tips)
    ctl = CentralizedSMC(est, gains=CentralizedGains(), dofs=("x", "y", "psi"), reference=ik,
                         thrust_limit=30.0, torque_limit=10.0)
    err = []
    for k in range(3000):
        cmd = ctl(Measurement.from_plant(plant))
        plant.step(tau=cmd.tau, voltage=cmd.voltage)
        if k % 10 == 9:
            t = plant.state.t
            err.append([np.linalg.norm(plant.data.site_xpos[s] - path_point(pa, t)[0])
                        for s, pa in zip(sites, paths)])
    err = np.array(err)
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    assert np.all(rms < 3e-3) and np.all(err.max(axis=0) < 5e-3), (rms, err.max(axis=0))
    assert abs(plant.state.eta[1]) < 1e-9 and abs(plant.state.eta[5]) < 1e-9
