"""pool-replay: the Hinsdale 2023 trials replayed on mjcf/bluerov2-alpha5.xml (docs/platform.md).

The metrics are checked against an independent numpy computation from the raw files and against the
published no-rotation baselines; the CLI writes the promised folder; a trial folder of one's own
(DIR/ID, plain or gzipped csv) gives the same numbers as the shipped copy; the slow test is the
validation itself, on the 12 `_alt_` trials, against the bar of issue 13."""
import gzip
import json
import shutil

import numpy as np
import pytest

from urvm_mj.cli import main
from urvm_mj.experiments import pool_replay as pr
from urvm_mj.experiments import run_experiment

TRIAL = "_alt_008-1"
# BASELINES.md section 4, "no-rotation pitch RMS0" (their 25 Hz rows; ours are the 50 Hz grid)
PUBLISHED_STILL_PITCH = {"_alt_001-0": 3.94, "_alt_001-1": 2.54, "_alt_001-2": 5.73, "_alt_002-0": 7.33,
                         "_alt_002-1": 9.16, "_alt_008-1": 3.90, "_alt_008-2": 4.62, "_alt_009-0": 7.53,
                         "_alt_009-1": 10.17, "_alt_011-0": 0.64, "_alt_011-1": 4.11, "_alt_011-2": 4.57}


def _imu_pitch_roll_independently(folder, tid, t):
    """IMU roll and pitch on t from the raw csv, written out from the quaternion formulas (z up), then
    turned to our z-down angles (roll the same, pitch negated)."""
    with gzip.open(folder / f"traj{tid}_imu.csv.gz", "rt") as f:
        a = np.loadtxt(f, delimiter=",", skiprows=1)
    ts, x, y, z, w = a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4]
    qi = np.array([np.interp(t, ts, c) for c in (w, x, y, z)])
    qi /= np.linalg.norm(qi, axis=0)
    w, x, y, z = qi
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - x * z), -1, 1))
    return roll, -pitch


def test_still_baselines_match_the_published_ones():
    for tid, ref in PUBLISHED_STILL_PITCH.items():
        tr = pr.load_trial(tid)
        t = pr.grid(tr)
        still = pr.rpy(pr.initial_attitude(tr.imu_t, tr.imu_quat))
        got = np.degrees(pr.rmse(still[1], pr.measured(tr, t)["rpy"][:, 1]))
        assert got == pytest.approx(ref, abs=0.03), tid


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool")
    folder, result = run_experiment("pool-replay", out, rerun="save", progress=False, trial=[TRIAL],
                                    duration=3.0)
    return folder, result


def test_short_replay_metrics_are_their_definitions(short_run):
    folder, result = short_run
    npz = np.load(folder / f"{TRIAL}.npz")
    t = npz["t"]
    assert t[0] == 0.0 and np.allclose(np.diff(t), 0.02) and t[-1] == pytest.approx(3.0)
    roll, pitch = _imu_pitch_roll_independently(pr.DATA, TRIAL, t)
    m = json.loads((folder / "metrics.json").read_text())
    per = m["per_trial"][TRIAL]
    rms = lambda a, b: np.degrees(np.sqrt(np.mean((a - b) ** 2)))  # noqa: E731
    assert per["pitch_rmse_deg"] == pytest.approx(rms(npz["eta"][:, 4], pitch), rel=1e-6)
    assert per["roll_rmse_deg"] == pytest.approx(rms(npz["eta"][:, 3], roll), rel=1e-6)
    # "no rotation": the initial attitude (mean of the interpolated quaternion over -0.03 ... 0.03 s)
    roll0, pitch0 = _imu_pitch_roll_independently(pr.DATA, TRIAL, np.arange(-3, 4) * 0.01)
    assert per["pitch_rmse_still_deg"] == pytest.approx(rms(pitch0.mean(), pitch), abs=2e-4)
    assert per["roll_rmse_still_deg"] == pytest.approx(rms(roll0.mean(), roll), abs=2e-4)
    assert m["pitch_rmse_deg"] == per["pitch_rmse_deg"] and m["n_trials"] == 1
    # the simulation starts at the measured attitude and the servo follows the measured joints
    np.testing.assert_allclose(npz["eta"][0, 3:5], [roll0.mean(), pitch0.mean()], atol=2e-5)
    assert np.all(np.array(per["joint_tracking_rmse_deg"]) < 1.0)
    assert np.all(np.array(per["max_abs_tau_Nm"]) <= pr.TORQUE_LIMITS)


def test_short_replay_folder(short_run):
    folder, result = short_run
    names = {p.name for p in folder.iterdir()}
    assert {f"{TRIAL}.npz", f"measured_{TRIAL}.npz", "metrics.json", "summary.md", "recording.rrd",
            f"{TRIAL}_attitude.png", "pitch_rmse_summary.png"} <= names
    npz = np.load(folder / f"{TRIAL}.npz")
    for k in ("eta", "rpy_measured", "rpy_mocap", "position_measured", "q", "q_measured", "qpos", "tau"):
        assert len(npz[k]) == len(npz["t"]), k
    ghost = np.load(folder / f"measured_{TRIAL}.npz")
    assert ghost["qpos"].shape == (len(npz["t"]), 11)
    np.testing.assert_allclose(ghost["q"], npz["q_measured"])
    assert TRIAL in (folder / "summary.md").read_text()


def test_own_trial_folder_plain_or_gzipped_gives_the_same_result(tmp_path, short_run):
    _, ref = short_run
    plain = tmp_path / "plain"
    plain.mkdir()
    for f in pr.DATA.glob(f"*{TRIAL}*"):
        if f.suffix == ".gz":
            with gzip.open(f, "rb") as src, open(plain / f.name[:-3], "wb") as dst:
                shutil.copyfileobj(src, dst)
        else:
            shutil.copy(f, plain / f.name)
    r = pr.simulate(trial=[str(plain / TRIAL)], duration=3.0, progress=False)
    a, b = r.case(TRIAL), ref.case(TRIAL)
    for k in ("eta", "nu", "q", "qd", "tau", "rpy_measured"):
        assert np.array_equal(a[k], b[k]), k          # bit-identical: same inputs, same numbers


def test_cli_refuses_bad_trials(tmp_path, capsys):
    assert main(["experiment", "pool-replay", "--trial", "no-such-trial", "--out", str(tmp_path)]) == 2
    assert "no-such-trial" in capsys.readouterr().err
    assert main(["experiment", "pool-replay", "--trial", str(tmp_path / "nowhere" / "x"), "--out",
                 str(tmp_path)]) == 2
    assert main(["experiment", "fixed-base", "--trial", TRIAL, "--out", str(tmp_path)]) == 2
    assert "pool-replay" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []       # nothing simulated, nothing written
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="_imu.csv"):
        pr.load_trial(str(tmp_path / "empty" / TRIAL))


@pytest.mark.slow
def test_validation_on_the_12_alt_trials(tmp_path):
    """Issue 13's bar: mean pitch RMSE against the IMU over the 12 `_alt_` trials below the authors'
    simulator (2.41 deg), and below half the no-rotation baseline on every trial where the arm moves
    the vehicle (IMU pitch std > 1 deg). Nothing in the model was fitted to these trials."""
    assert main(["experiment", "pool-replay", "--out", str(tmp_path), "--rerun", "none", "--quiet"]) == 0
    m = json.loads((tmp_path / "pool-replay" / "metrics.json").read_text())
    print("\n" + (tmp_path / "pool-replay" / "summary.md").read_text())
    assert m["n_trials"] == 12 and sorted(m["per_trial"]) == sorted(pr.ALT_TRIALS)
    assert m["pitch_rmse_still_deg"] == pytest.approx(5.35, abs=0.01)
    assert m["pitch_rmse_deg"] < 2.41
    assert m["trials_pitch_below_half_still"] == m["trials_pitch_std_above_1deg"]
    assert len(m["trials_pitch_std_above_1deg"]) == 11          # all but _alt_011-0 (std 0.44 deg)
    assert m["roll_rmse_deg"] < 1.41                            # their roll: 1.41 deg


def test_linear_drag_option(short_run):
    """Wu's linear terms (which the MJCF cannot carry) as an external wrench: active, and checked."""
    _, ref = short_run
    sim, _, m = pr.replay(TRIAL, duration=3.0, linear_drag=pr.WU_LINEAR_DRAG)
    base = ref.case(TRIAL)
    assert not np.array_equal(sim["nu"], base["nu"])
    # damping: the vehicle turns more slowly with it than without
    assert np.sqrt(np.mean(sim["nu"][:, 3:] ** 2)) < np.sqrt(np.mean(base["nu"][:, 3:] ** 2))
    with pytest.raises(ValueError, match="linear_drag"):
        pr.replay(TRIAL, duration=0.1, linear_drag=[1, 1, 1, -0.1, 0, 0])
