"""StationKeeper: f_hat is eq 6.9 (checked against MuJoCo), zero-order hold, errors in the body frame."""
import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.control import Measurement, SMCGains, StationKeeper, pose_error_body, sliding_mode
from urvm_mj.model import URVM


@pytest.fixture(scope="module")
def est():
    return URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)


def _moving_plant():
    p = Plant(thrusters=False)
    p.set_state(eta=[0.1, -0.2, 0.0, 0.0, 0.0, 0.4], nu=[0.1, 0.05, 0, 0, 0, 0.1], q=[0.3, 0.1, 0.2],
                qd=[1.0, 0.2, -0.1])
    return p


def test_f_hat_is_the_plants_acceleration_at_zero_control_for_the_true_description():
    """eq 6.9 with the nominal description equals MuJoCo's nu_dot with no thrust (independent)."""
    p = _moving_plant()
    tau = np.array([2.5, 0.3, -0.2])
    keeper = StationKeeper(URVM.thesis(), model="aba")
    keeper(Measurement.from_plant(p, tau=tau))
    assert np.allclose(keeper.last["f_hat"], p.accelerations(tau=tau).nu_dot, atol=1e-9)


def test_wrench_is_the_sliding_mode_law_per_dof(est):
    p = _moving_plant()
    target = np.zeros(6)
    keeper = StationKeeper(est, target=target)
    m = Measurement.from_plant(p, tau=[2.5, 0, 0])
    keeper(m)
    L = keeper.last
    e = pose_error_body(m.eta, target)
    R = np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]])
    assert np.allclose(e[:2], R.T @ [0.1, -0.2], atol=1e-12) and e[5] == pytest.approx(0.4)
    g = SMCGains.thesis()
    for j, (d, col) in enumerate((("x", 0), ("y", 1), ("psi", 5))):
        u, s, _ = sliding_mode(g[d], e[col], m.nu[col], L["f_hat"][col])
        assert L["wrench_cmd"][col] == pytest.approx(u, rel=1e-12)
        assert L["s"][j] == pytest.approx(s, rel=1e-12)
    assert np.all(L["wrench_cmd"][[2, 3, 4]] == 0.0)
    assert np.allclose(L["boundary_layer"], 0.02)


def test_heading_error_wraps():
    e = pose_error_body(np.array([0, 0, 0, 0, 0, 3.1]), np.array([0, 0, 0, 0, 0, -3.1]))
    assert e[5] == pytest.approx(6.2 - 2 * np.pi)


def test_zero_order_hold_at_the_period(est):
    p = _moving_plant()
    keeper = StationKeeper(est, period=0.005)
    volts, snapshots = [], []
    for k in range(12):
        m = Measurement(t=k * 0.001, eta=p.state.eta, nu=p.state.nu * (1 + k), q=p.state.q, qd=p.state.qd,
                        tau=[1.0, 0, 0], omega=np.zeros(4))
        volts.append(keeper(m).copy())
        snapshots.append(keeper.last)
    updates = len({id(s) for s in snapshots})
    V = np.array(volts)
    assert np.array_equal(V[0], V[4]) and np.array_equal(V[5], V[9])      # held for 5 ms
    assert not np.array_equal(V[4], V[5]) and not np.array_equal(V[9], V[10])
    assert updates == 3                                                   # t = 0, 5, 10 ms


def test_bad_options(est):
    with pytest.raises(ValueError, match="model must be"):
        StationKeeper(est, model="pid")
    with pytest.raises(KeyError, match="'z'"):
        StationKeeper(est, dofs=("x", "z"))
    with pytest.raises(ValueError, match="period"):
        StationKeeper(est, period=0.0)


def test_model_inertia_option_places_the_controlled_accelerations():
    """inertia='model' with the true description: applying the commanded wrench to MuJoCo's plant
    gives the controlled DOFs exactly the sliding-mode acceleration -lambda e_dot - k sat(s/Phi)."""
    p = _moving_plant()
    tau = np.array([2.5, 0.3, -0.2])
    keeper = StationKeeper(URVM.thesis(), model="aba", inertia="model", target=np.zeros(6))
    m = Measurement.from_plant(p, tau=tau)
    keeper(m)
    L = keeper.last
    nu_dot = p.accelerations(tau=tau, wrench=L["wrench_cmd"]).nu_dot
    g = SMCGains.thesis()
    for j, (d, col) in enumerate((("x", 0), ("y", 1), ("psi", 5))):
        want = -g[d].lam * m.nu[col] - L["k"][j] * np.clip(L["s"][j] / g[d].boundary_layer, -1, 1)
        assert nu_dot[col] == pytest.approx(want, abs=1e-9)
    with pytest.raises(ValueError, match="inertia"):
        StationKeeper(URVM.thesis(), inertia="guess")
