"""Bad input gets an error that names what is wrong, and a diverging run says where it went."""
import numpy as np
import pytest

from urvm_mj import Plant, SimulationDiverged


def _edited(spec, name, data):
    n = spec.numeric(name)
    n.data = data
    n.size = len(data)
    return spec


def test_body_without_annotations(thesis):
    s = thesis()
    s.delete(s.numeric("urvm:link2:added_mass"))
    with pytest.raises(ValueError, match=r"body 'link2'.*urvm:link2:added_mass"):
        Plant(s)


def test_non_symmetric_added_mass(thesis):
    M = np.diag([16.54, 18, 115.8, 2.654, 3.438, 0.249])
    M[0, 5] = 1.0
    with pytest.raises(ValueError, match=r"vehicle.*not symmetric.*M\[0,5\]"):
        Plant(_edited(thesis(), "urvm:vehicle:added_mass", M.ravel().tolist()))


def test_added_mass_not_positive_semidefinite(thesis):
    with pytest.raises(ValueError, match=r"link1.*not positive semi-definite"):
        Plant(_edited(thesis(), "urvm:link1:added_mass", [0, -0.1078, 0.1078, 0, 0.0017, 0.0017]))


def test_wrong_added_mass_size(thesis):
    with pytest.raises(ValueError, match=r"link3.*expected 6 \(diagonal\) or 36"):
        Plant(_edited(thesis(), "urvm:link3:added_mass", [1, 2, 3]))


def test_negative_displaced_mass(thesis):
    with pytest.raises(ValueError, match=r"vehicle.*displaced_mass.*-32"):
        Plant(_edited(thesis(), "urvm:vehicle:displaced_mass", [-32.0]))


def test_negative_body_mass(thesis):
    s = thesis()
    s.body("link2").mass = -1.0
    with pytest.raises(ValueError, match=r"mass"):
        Plant(s)


def test_unknown_annotation_is_a_typo_not_a_silence(thesis):
    s = thesis()
    s.add_numeric(name="urvm:link1:drag_coeff", data=[1.1])
    with pytest.raises(ValueError, match=r"unknown annotation 'urvm:link1:drag_coeff'"):
        Plant(s)


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="nope.xml"):
        Plant("nope.xml")


@pytest.mark.parametrize("kw, match", [
    (dict(tau=[np.nan, 0, 0]), r"tau .* not finite"),
    (dict(voltage=[0, 0, np.inf, 0]), r"voltage .* not finite"),
    (dict(wrench=[0, 0, 0]), r"wrench .* must have 6 entries"),
    (dict(tau=[1.0, 2.0]), r"tau .* must have 3 entries"),
])
def test_bad_inputs(kw, match):
    p = Plant()
    with pytest.raises(ValueError, match=match):
        p.step(**kw)


@pytest.mark.parametrize("kw, match", [
    (dict(eta=[0, 0, np.nan, 0, 0, 0]), r"eta .* not finite"),
    (dict(q=[0, 0]), r"q must have 3 entries"),
    (dict(omega=[np.inf, 0, 0, 0]), r"omega .* not finite"),
])
def test_bad_state(kw, match):
    p = Plant()
    with pytest.raises(ValueError, match=match):
        p.set_state(**kw)


def test_welded_vehicle_refuses_a_pose():
    p = Plant(fixed_base=True)
    with pytest.raises(ValueError, match="welded"):
        p.set_state(eta=[1, 0, 0, 0, 0, 0])


def test_diverging_run_reports_time_and_last_finite_state():
    p = Plant(thrusters=False, drag=False)
    p.set_state(nu=[0, 0, 0, 1e154, 0, 0])   # squares overflow within a step
    with pytest.raises(SimulationDiverged, match=r"diverged at t = .* last finite state at t = 0") as e:
        p.step(n=10)
    assert np.all(np.isfinite(e.value.last_state.nu))
    assert np.all(np.isfinite(p.data.qpos))    # the data is left at the last finite state
