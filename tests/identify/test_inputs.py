"""Parameters by name: the catalogue of the shipped model, the perturbed MJCF (the values land where
they should, nothing else changes), the IMU mount correction, the split by planned trajectory, and bad
input refused with an error naming it before any replay runs (API and CLI)."""
import shutil

import mujoco
import numpy as np
import pytest

from urvm_mj import cli
from urvm_mj.experiments import pool_replay as pr

pytest.importorskip("scipy")
from urvm_mj.identify import ModelSource, ParameterError, corrected_trial, defaults, identify  # noqa: E402
from urvm_mj.identify.residuals import imu_reading, load_resting, resting_measured  # noqa: E402

MJCF = pr.shipped_mjcf()


@pytest.fixture
def no_replay(monkeypatch):
    """Any replay is a failure: the errors must come first."""
    def boom(*a, **k):
        raise AssertionError("a replay ran before the bad input was refused")
    monkeypatch.setattr(pr, "replay_many", boom)


def test_the_shipped_model_offers_its_annotations_joints_and_sensors():
    names = ModelSource(MJCF).names()
    for n in ("vehicle:mass", "vehicle:com:x", "vehicle:displaced_mass", "vehicle:buoyancy_center:y",
              "vehicle:added_mass:M", "vehicle:drag_coef:z", "vehicle:rot_drag_coef:K",
              "wrist:added_mass:scale",
              "upperarm:drag_coef", "joint:shoulder:damping", "joint:wrist:armature", "imu:roll", "imu:pitch",
              "time_offset"):
        assert n in names, n


def test_the_perturbed_model_has_the_new_values_and_nothing_else_changes():
    src = ModelSource(MJCF)
    names = ["vehicle:mass", "vehicle:com:z", "vehicle:buoyancy_center:x", "vehicle:added_mass:M",
             "vehicle:rot_drag_coef:M", "upperarm:added_mass:scale", "joint:elbow:damping"]
    ps = src.select(names)
    vals = [15.0, 0.01, 0.012, 0.3, 2 * 6.154265372, 2.0, 0.25]
    base = mujoco.MjModel.from_xml_path(str(MJCF))
    m = mujoco.MjModel.from_xml_string(src.xml(ps, vals))
    nominal = mujoco.MjModel.from_xml_string(src.xml([], []))
    for f in ("body_mass", "body_ipos", "body_inertia", "dof_damping", "numeric_data"):
        assert np.array_equal(getattr(nominal, f), getattr(base, f)), f
    veh = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    assert m.body_mass[veh] == 15.0 and m.body_ipos[veh][2] == 0.01
    elbow = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "elbow")]
    assert m.dof_damping[elbow] == 0.25

    def numeric(model, key):
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, key)
        return model.numeric_data[model.numeric_adr[i]:model.numeric_adr[i] + model.numeric_size[i]]

    assert numeric(m, "urvm:vehicle:buoyancy_center")[0] == 0.012
    am0, am = numeric(base, "urvm:vehicle:added_mass"), numeric(m, "urvm:vehicle:added_mass")
    assert am[4] == 0.3 and np.array_equal(np.delete(am, 4), np.delete(am0, 4))
    rd0, rd = numeric(base, "urvm:vehicle:rot_drag_coef"), numeric(m, "urvm:vehicle:rot_drag_coef")
    np.testing.assert_allclose(rd[3:6], 2 * rd0[3:6], rtol=1e-15)
    assert np.array_equal(rd[:3], rd0[:3]) and np.array_equal(rd[6:], rd0[6:])
    np.testing.assert_allclose(numeric(m, "urvm:upperarm:added_mass"),
                               2 * numeric(base, "urvm:upperarm:added_mass"), rtol=1e-15)
    assert MJCF.read_text() == src.text      # the file itself is untouched


def test_an_unknown_parameter_names_the_mjcf_and_the_valid_names():
    src = ModelSource(MJCF)
    with pytest.raises(ParameterError) as e:
        src.select(["vehicle:buoyancy_centre:x"])
    assert str(MJCF) in str(e.value) and "vehicle:buoyancy_center:x" in str(e.value)
    with pytest.raises(ParameterError, match="friction loss is refused"):
        src.select(["joint:shoulder:frictionloss"])
    with pytest.raises(ParameterError, match="prior sigma must be > 0"):
        src.select(["imu:roll"], priors={"imu:roll": (0.0, 0.0)})
    with pytest.raises(ParameterError, match="mean inside"):
        src.select(["imu:roll"], priors={"imu:roll": (1.0, 0.01)})
    with pytest.raises(ParameterError, match="not selected"):
        src.select(["imu:roll"], bounds={"imu:pitch": (-1, 1)})
    with pytest.raises(ParameterError, match="needs the training trials"):
        src.select(["time_offset"])


def test_bad_fit_inputs_are_refused_before_any_replay(no_replay):
    tr = pr.load_trial("_alt_011-0")
    with pytest.raises(ValueError, match="both sides"):
        identify(MJCF, [tr], [tr], params=["imu:roll"])
    with pytest.raises(ValueError, match="no training trial"):
        identify(MJCF, [], params=["imu:roll"])
    with pytest.raises(ValueError, match="channels must be"):
        identify(MJCF, [tr], params=["imu:roll"], channels=["yaw"])
    with pytest.raises(ParameterError, match="no parameter 'vehicle:colour'"):
        identify(MJCF, [tr], params=["vehicle:colour"])
    with pytest.raises(FileNotFoundError, match="not a shipped model"):
        identify("no-such-model.xml", [tr], params=["imu:roll"])


def test_the_mount_correction_is_a_rotation_of_the_measurement_and_undoes_itself():
    tr = pr.load_trial("_alt_011-0")
    r, p = np.radians(1.2), np.radians(-0.7)
    c = corrected_trial(tr, imu_roll=r, imu_pitch=p)
    # the corrected attitude, read by an IMU with that mount, is the logged one
    t = pr.grid(tr)[:50]
    body = pr.rpy(pr.attitude(c.imu_t, c.imu_quat, t))
    logged = pr.rpy(pr.attitude(tr.imu_t, tr.imu_quat, t))
    np.testing.assert_allclose(imu_reading(body, r, p), logged[:, :2], atol=1e-12)
    assert corrected_trial(tr) is tr
    rest = load_resting(pr.DATA)[0]
    np.testing.assert_allclose(imu_reading(np.array([*resting_measured(rest, r, p), rest.rpy[2]]), r, p),
                               rest.rpy[:2], atol=1e-12)


def test_the_default_split_keeps_every_planned_trajectory_on_one_side():
    rows = defaults.manifest(pr.DATA)
    train, val = defaults.split(pr.DATA)
    assert sorted(val) == sorted(pr.ALT_TRIALS)
    assert not {defaults.planned_trajectory(i, rows) for i in train} & {defaults.planned_trajectory(i, rows)
                                                                        for i in val}
    assert all(rows[i]["quality"] in defaults.GOOD_QUALITY for i in train)
    t2, v2 = defaults.split(pr.DATA, train=["006-3"])
    assert t2 == ["006-3"] and "006-0" not in v2 and "_alt_011-0" in v2
    with pytest.raises(ValueError, match=r"planned trajectories \['traj006'\] have repeats on both sides"):
        defaults.split(pr.DATA, train=["006-3"], validate=["006-0"])
    with pytest.raises(ValueError, match=r"--train: no trial \['999-0'\]"):
        defaults.split(pr.DATA, train=["999-0"])


def _cli(capsys, *args):
    code = cli.main(["identify", *args])
    return code, capsys.readouterr()


def test_cli_refuses_bad_input_before_anything_runs_or_is_written(tmp_path, capsys, no_replay):
    out = tmp_path / "runs"
    for args, words in ((["--mjcf", "nope.xml"], "--mjcf"),
                        (["--params", "vehicle:nothing"], "no parameter 'vehicle:nothing'"),
                        (["--train", "999-0"], "no trial ['999-0']"),
                        (["--trials", str(tmp_path / "missing")], "not a folder"),
                        (["--train", "006-3", "--validate", "006-0"], "both sides")):
        code, io = _cli(capsys, *args, "--out", str(out))
        assert code == 2 and words in io.err, (args, io.err)
        assert not (out / "identify").exists()
    (out / "identify").mkdir(parents=True)
    (out / "identify" / "keep.txt").write_text("mine")
    code, io = _cli(capsys, "--out", str(out))
    assert code == 2 and "--overwrite" in io.err
    assert (out / "identify" / "keep.txt").read_text() == "mine"
    code, io = _cli(capsys, "--params", "list")
    assert code == 0 and "vehicle:buoyancy_center:x" in io.out


@pytest.mark.slow
def test_cli_writes_the_identified_model_fit_json_and_figures(tmp_path, capsys):
    import json
    trials = tmp_path / "trials"
    trials.mkdir()
    for tid in ("_alt_011-0", "_alt_008-1"):
        for f in pr.DATA.glob(f"*{tid}*"):
            shutil.copy(f, trials / f.name)
    code, io = _cli(capsys, "--trials", str(trials), "--train", "_alt_011-0", "--validate", "_alt_008-1",
                    "--params", "vehicle:buoyancy_center:x", "--max-nfev", "2", "--bootstrap", "0", "--quiet",
                    "--out", str(tmp_path / "out"))
    assert code == 0, io.err
    assert io.err == ""
    folder = tmp_path / "out" / "identify"
    fit = json.loads((folder / "fit.json").read_text())
    assert fit["train"] == ["_alt_011-0"] and fit["validate"] == ["_alt_008-1"]
    assert set(fit["per_trial"]) == {"_alt_011-0", "_alt_008-1"}
    xml = (folder / "identified.xml").read_text()
    assert "vehicle:buoyancy_center:x" in xml and "_alt_011-0" in xml
    m = mujoco.MjModel.from_xml_string(xml)
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "urvm:vehicle:buoyancy_center")
    assert m.numeric_data[m.numeric_adr[i]] == fit["parameters"][0]["value"]
    assert not [p.name for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]


def test_a_time_offset_is_one_parameter_per_trial_and_moves_only_its_own_trial():
    from dataclasses import replace

    from urvm_mj.identify.fit import _Problem
    from urvm_mj.identify.residuals import DEFAULT_CHANNELS, sensor_noise
    trials = []
    for tid in ("_alt_008-1", "_alt_011-1"):
        tr = pr.load_trial(tid)
        keep = tr.imu_t <= 1.6
        trials.append(replace(tr, imu_t=tr.imu_t[keep], imu_quat=tr.imu_quat[keep], gyro=tr.gyro[keep]))
    src = ModelSource(MJCF)
    ps = src.select(["time_offset"], trials=[t.id for t in trials])
    assert [p.name for p in ps] == ["time_offset:_alt_008-1", "time_offset:_alt_011-1"]
    prob = _Problem(src, ps, trials, [], DEFAULT_CHANNELS, sensor_noise(trials), 1, None, lambda s: None)
    # the comparison window leaves room for the largest offset: every replay has the same samples
    assert all((prob.n[t.id] - 1) * pr.GRID <= t.t_end - 0.5 for t in trials)
    Jd, Jr = prob.jacobian(np.zeros(2), np.ones(2, bool))
    n0 = prob.n[trials[0].id] * len(DEFAULT_CHANNELS)
    assert np.any(Jd[:n0, 0]) and not np.any(Jd[n0:, 0])
    assert np.any(Jd[n0:, 1]) and not np.any(Jd[:n0, 1])
    assert Jr.shape == (0, 2)
