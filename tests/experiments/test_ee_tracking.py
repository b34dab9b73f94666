"""ee-tracking (docs/experiments/ee-tracking.md): on the thesis vehicle and on a fully actuated one,
the centralized controller's end-effector RMS error is below the decentralized one's (both numbers
reported); the run writes its npz, metrics, figures and a Rerun recording with the desired path."""
import json

import numpy as np
import pytest

from urvm_mj.experiments import registry, run_experiment
from urvm_mj.experiments.ee_tracking import fully_actuated_description, simulate
from urvm_mj.model import Model, rnea
from urvm_mj.model.model import Data
from urvm_mj.state import State


@pytest.fixture(scope="module", params=["thesis", "fully-actuated"])
def result(request):
    return simulate(vehicle=request.param, progress=False, record_every=20)


@pytest.mark.slow
def test_centralized_beats_decentralized_on_the_end_effector(result):
    m = result.metrics
    rc, rd = m["ee_error_rms_centralized_m"], m["ee_error_rms_decentralized_m"]
    print(f"{m['vehicle']}: ee RMS centralized {rc * 1000:.1f} mm, decentralized {rd * 1000:.1f} mm")
    assert rc < 0.6 * rd
    assert m["ee_error_rms_ratio_centralized_over_decentralized"] == pytest.approx(rc / rd)
    # the metrics are what the series say
    c = result.case("centralized")
    err = np.linalg.norm(c["ee"] - c["ee_desired"], axis=1)
    assert rc == pytest.approx(float(np.sqrt(np.mean(err ** 2))))
    assert m["thrust_peak_centralized_N"] == pytest.approx(float(np.max(np.abs(c["thrust"]))))
    assert m["thrust_peak_centralized_N"] <= m["thrust_limit_N"] * 1.01   # delivered, not commanded
    assert m["joint_torque_peak_centralized_Nm"] <= m["torque_limit_Nm"]
    for k, v in m.items():
        if isinstance(v, float):
            assert np.isfinite(v), k


@pytest.mark.slow
def test_the_pulse_is_what_costs_the_decentralized_run(result):
    """Before the pulse (t < 1 s) both follow the path within 1 cm; the pulse drives the excursion."""
    for name in ("decentralized", "centralized"):
        c = result.case(name)
        before = c["t"] < 1.0
        assert np.max(c["ee_error"][before, 0]) < 0.01
        assert np.max(c["ee_error"][~before, 0]) > np.max(c["ee_error"][before, 0])
    assert result.metrics["vehicle_excursion_decentralized_m"] > 0.01


@pytest.mark.slow
def test_controlled_dofs_follow_the_vehicle(result):
    dofs = result.metrics["controlled_vehicle_dofs"]
    assert dofs == (["x", "y", "psi"] if result.metrics["vehicle"] == "thesis"
                    else ["x", "y", "z", "phi", "theta", "psi"])
    d = result.case("desired")
    np.testing.assert_array_equal(d["t"], result.case("centralized")["t"])
    assert result.ideal_case == "desired"


def test_fully_actuated_layout_has_rank_six():
    desc = fully_actuated_description()
    assert desc.n_thrusters == 8
    assert np.linalg.matrix_rank(desc.thruster_map()) == 6
    # the same rigid body as the thesis vehicle: its inverse dynamics at rest agree
    from urvm_mj.model import URVM
    st = State(q=[0.3, 0.6, -1.2], qd=np.zeros(3))
    a, b = Model(desc), Model(URVM.thesis())
    np.testing.assert_allclose(rnea(a, Data(a), st).tau, rnea(b, Data(b), st).tau)


def test_registered_and_written(tmp_path):
    assert "ee-tracking" in registry.names()
    folder, res = run_experiment("ee-tracking", tmp_path, progress=False, duration=0.2, record_every=20)
    names = {p.name for p in folder.iterdir()}
    assert {"decentralized.npz", "centralized.npz", "desired.npz", "metrics.json", "ee_path.png",
            "ee_error_effort.png", "recording.rrd"} <= names
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["ee_error_rms_centralized_m"] == pytest.approx(res.metrics["ee_error_rms_centralized_m"])
    with np.load(folder / "desired.npz") as z:
        assert z["ee"].shape == (len(z["t"]), 3)


def test_line_and_callable_paths_and_bad_options():
    r = simulate(path="line", cases=("centralized",), duration=0.3, progress=False, record_every=50)
    c = r.case("centralized")
    assert np.all(np.isfinite(c["ee"])) and "decentralized" not in r.cases
    p0 = c["ee_desired"][0]
    r = simulate(path=lambda t: p0 + np.array([0.0, 0.02 * t, 0.0]), cases=("centralized",), duration=0.3,
                 progress=False, record_every=50)
    np.testing.assert_allclose(r.case("desired")["ee"][-1], p0 + [0.0, 0.006, 0.0], atol=1e-12)
    assert r.metrics["path"] == "callable"
    with pytest.raises(ValueError, match="unknown case 'hover'"):
        simulate(cases=("hover",), progress=False)
    with pytest.raises(ValueError, match="vehicle must be one of"):
        simulate(vehicle="submarine", progress=False)
    with pytest.raises(ValueError, match="path must be 'circle', 'line'"):
        simulate(path="spiral", progress=False)
