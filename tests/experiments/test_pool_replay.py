"""pool-replay: the Hinsdale 2023 trials replayed on mjcf/bluerov2-alpha5.xml (docs/platform.md).

The metrics are checked against an independent numpy computation from the raw files and against the
published no-rotation baselines; the CLI writes the promised folder; a trial folder of one's own
(DIR/ID, plain or gzipped csv) gives the same numbers as the shipped copy; the slow test is the
validation itself, on the 12 `_alt_` trials: mean pitch RMSE below the authors' simulator's."""
import gzip
import json
import shutil

import mujoco
import numpy as np
import pytest

from urvm_mj.cli import main
from urvm_mj.experiments import pool_replay as pr
from urvm_mj.experiments import run_experiment
from urvm_mj.loop import replay as replay_compiled
from urvm_mj.plant import SimulationDiverged
from urvm_mj.plant.backends import native_available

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
    """The validation bar: mean pitch RMSE against the IMU over the 12 `_alt_` trials below the authors'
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


# -- the compiled replay (urvm_mj/native/src/urvm_replay.c) ---------------------------------------
requires_native = pytest.mark.skipif(not native_available()[0], reason="native plugin unavailable")
EQ_TRIALS = ("_alt_001-0", "_alt_011-0")


def _assert_same_results(got, ref, atol):
    for part_got, part_ref in zip(got[:2], ref[:2]):
        assert part_got.keys() == part_ref.keys()
        for k, v in part_ref.items():
            np.testing.assert_allclose(part_got[k], v, rtol=0, atol=atol, err_msg=k)
    assert got[2].keys() == ref[2].keys()
    for k, v in ref[2].items():
        np.testing.assert_allclose(got[2][k], v, rtol=0, atol=atol, err_msg=k)


@requires_native
def test_compiled_replay_equals_the_python_loop():
    """The servo, the held linear drag and the guarded steps in C give the Python loop's results on
    the same (native) plant: every recorded series and metric to 1e-9 (in fact bit for bit)."""
    for tid, lin in zip(EQ_TRIALS, (None, pr.WU_LINEAR_DRAG)):
        ref = pr.replay_python(tid, duration=1.5, linear_drag=lin, backend="native")
        got = pr.replay(tid, duration=1.5, linear_drag=lin, backend="native")
        _assert_same_results(got, ref, atol=1e-9)
        assert np.any(got[0]["tau"] != 0) and len(got[0]["t"]) == 76


@requires_native
def test_compiled_servo_equals_joint_servo_in_saturation(monkeypatch):
    """Torque limits far below what the joints ask for: the clipped torque and the conditional
    integration (anti-windup) branches of JointServo.torque, in C and in Python, agree."""
    monkeypatch.setattr(pr, "TORQUE_LIMITS", np.array([0.05, 0.08, 0.03, 0.02]))
    ref = pr.replay_python(EQ_TRIALS[0], duration=0.6, backend="native")
    got = pr.replay(EQ_TRIALS[0], duration=0.6, backend="native")
    assert np.any(np.abs(ref[0]["tau"]) == pr.TORQUE_LIMITS)          # saturated
    _assert_same_results(got, ref, atol=1e-9)


@requires_native
def test_replay_many_is_bit_identical_whatever_the_threads_and_the_call_split(monkeypatch):
    trials = pr.load_trials(["_alt_001-0", "_alt_008-2", "_alt_011-1"])
    one = pr.replay_many(trials, threads=1, duration=0.5)
    for threads in (2, 3):
        many = pr.replay_many(trials, threads=threads, duration=0.5)
        for a, b in zip(one, many):
            for k in a[0]:
                assert np.array_equal(a[0][k], b[0][k]), (threads, k)
    # trials resumed across many short foreign calls (the Ctrl-C granularity): the same bits
    monkeypatch.setattr(replay_compiled, "CALL_STEPS", 77)
    split = pr.replay_many(trials, threads=2, duration=0.5)
    for a, b in zip(one, split):
        for k in a[0]:
            assert np.array_equal(a[0][k], b[0][k]), k
    # and each equals replay() of the trial alone, on a model compiled for it alone
    alone = pr.replay(trials[1], duration=0.5)
    assert all(np.array_equal(alone[0][k], one[1][0][k]) for k in alone[0])


@requires_native
def test_replay_many_takes_the_model_as_path_shipped_name_xml_or_spec():
    path = pr.shipped_mjcf()
    ref = pr.replay_many([TRIAL], mjcf=path, duration=0.2)[0]
    for model in ("bluerov2-alpha5.xml", path.read_text(), mujoco.MjSpec.from_file(str(path))):
        got = pr.replay_many([TRIAL], mjcf=model, duration=0.2)[0]
        assert all(np.array_equal(got[0][k], ref[0][k]) for k in ref[0]), type(model)


def test_replay_many_refuses_bad_options_before_running():
    for threads in (0, -1, True, 1.5, "2"):
        with pytest.raises(ValueError, match="threads"):
            pr.replay_many([TRIAL], threads=threads)
    for duration in (-1.0, 0.0, 0.01, float("nan")):
        with pytest.raises(ValueError, match="duration"):
            pr.replay_many([TRIAL], duration=duration)
    with pytest.raises(ValueError, match="no trial"):
        pr.replay_many([])
    with pytest.raises(ValueError, match="backend"):
        pr.replay_many([TRIAL], backend="fortran")
    with pytest.raises(FileNotFoundError, match="nowhere.xml"):
        pr.replay_many([TRIAL], mjcf="nowhere.xml")


@requires_native
def test_a_diverging_replay_names_the_trial_in_both_loops():
    """A linear drag far too stiff for the explicit step: both loops stop at the same step, report
    the same last sane state and name the trial."""
    errors = []
    for run in (pr.replay_python, pr.replay):
        with pytest.raises(SimulationDiverged, match=TRIAL) as e:
            run(TRIAL, duration=0.2, linear_drag=[1e7] * 6, backend="native")
        errors.append(e.value)
    assert errors[0].t == errors[1].t
    assert np.array_equal(errors[0].last_state.nu, errors[1].last_state.nu)


def test_python_backend_replays_with_the_python_loop():
    sim, _, m = pr.replay(TRIAL, duration=0.1, backend="python")
    assert len(sim["t"]) == 6 and np.isfinite(m["pitch_rmse_deg"])


def test_cli_replays_the_model_given_by_mjcf(tmp_path, capsys):
    src = tmp_path / "model.xml"
    shutil.copy(pr.shipped_mjcf(), src)
    assert main(["experiment", "pool-replay", "--mjcf", "bluerov2-alpha5.xml", "--trial", TRIAL, "--out",
                 str(tmp_path / "a"), "--rerun", "none", "--quiet"]) == 0
    assert main(["experiment", "pool-replay", "--mjcf", str(src), "--trial", TRIAL, "--out",
                 str(tmp_path / "b"), "--rerun", "none", "--quiet"]) == 0
    a, b = (np.load(tmp_path / x / "pool-replay" / f"{TRIAL}.npz") for x in "ab")
    assert np.array_equal(a["eta"], b["eta"])
    capsys.readouterr()


def test_cli_refuses_a_bad_mjcf_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "out"
    missing = str(tmp_path / "nowhere.xml")
    assert main(["experiment", "pool-replay", "--mjcf", missing, "--out", str(out)]) == 2
    assert "nowhere.xml" in capsys.readouterr().err
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body>")
    assert main(["experiment", "pool-replay", "--mjcf", str(bad), "--out", str(out)]) == 2
    assert "bad.xml" in capsys.readouterr().err
    assert main(["experiment", "fixed-base", "--mjcf", "bluerov2-alpha5.xml", "--out", str(out)]) == 2
    assert "pool-replay" in capsys.readouterr().err
    assert not out.exists()


# -- the shipped data ------------------------------------------------------------------------------
def test_manifest_lists_every_shipped_trial_with_its_planned_trajectory_and_quality():
    man = pr.trial_manifest()
    assert sorted(man) == pr.shipped_trials() and len(man) == 46
    assert sum(r["trial"].startswith("_alt_") for r in man.values()) == 12
    # the authors' exclude list (DATASET.md section 7), as far as those trials are shipped
    assert sorted(t for t, r in man.items() if r["quality"] == "exclude") == [
        "009-1", "012-3", "019-1", "020-0", "_alt_009-0"]
    assert man["006-3"]["quality"] == "very_good" and man["019-0"]["mocap"] == "faulty"
    # a trial's planned trajectory and segment are its ID's; _alt_ and numbered sets never share one
    for tid, r in man.items():
        alt = tid.startswith("_alt_")
        assert r["planned"] == ("alt" if alt else "traj") + tid[-5:-2] and r["segment"] == int(tid[-1])
        assert r["planned_set"] == ("otherhome" if alt else "fullrange2")
    assert {r["planned"] for r in man.values()} >= {"traj006", "alt001"}
    assert man["006-4"]["start_time_s"] == pytest.approx(-0.2)


def test_all_is_every_shipped_trial():
    trials = pr.load_trials(["all"])
    assert [t.id for t in trials] == pr.shipped_trials()
    assert all(t.t_end > 0 for t in trials)


def test_fast_and_row_by_row_csv_readers_agree(monkeypatch):
    ref = pr.load_trial(TRIAL)
    monkeypatch.setattr(pr, "_fast_table", lambda text, columns: None)
    slow = pr.load_trial(TRIAL)
    for f in ("imu_t", "imu_quat", "gyro", "joint_t", "q", "mocap_t", "mocap_pos", "mocap_quat"):
        assert np.array_equal(getattr(ref, f), getattr(slow, f)), f


# -- damaged trial files: every error names the file and what is wrong ----------------------------
def _own_copy(tmp_path, gz=False):
    """The shipped TRIAL as a folder of one's own: plain csv (or the gzipped files as shipped)."""
    for f in pr.DATA.glob(f"*{TRIAL}*"):
        if f.suffix == ".gz" and not gz:
            (tmp_path / f.name[:-3]).write_bytes(gzip.decompress(f.read_bytes()))
        else:
            shutil.copy(f, tmp_path / f.name)
    return str(tmp_path / TRIAL)


def _set_cell(path, line, column, text):
    lines = path.read_text().split("\n")
    head = lines[0].split(",")
    cells = lines[line - 1].split(",")
    cells[head.index(column)] = text
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines))


def test_random_bytes_in_a_trial_csv_are_refused_naming_the_file(tmp_path):
    spec = _own_copy(tmp_path)
    bad = tmp_path / f"traj{TRIAL}_imu.csv"
    bad.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(ValueError, match=f"{bad}: not UTF-8"):
        pr.load_trial(spec)


def test_a_truncated_gzip_trial_file_is_refused_naming_the_file(tmp_path):
    spec = _own_copy(tmp_path, gz=True)
    bad = tmp_path / f"traj{TRIAL}_imu.csv.gz"
    bad.write_bytes(bad.read_bytes()[:9000])
    with pytest.raises(ValueError, match=f"{bad}: damaged gzip file"):
        pr.load_trial(spec)


def test_a_metadata_value_that_is_not_a_number_is_refused_naming_the_file(tmp_path):
    spec = _own_copy(tmp_path)
    meta = tmp_path / f"metadata_{TRIAL}.yml"
    for value in ("abc", "nan", "1e9"):
        meta.write_text(f"start_time: {value}\n")
        with pytest.raises(ValueError, match=f"{meta}: start_time '{value}' is not a number"):
            pr.load_trial(spec)


def test_a_nan_in_a_trial_csv_names_its_line_and_column(tmp_path):
    spec = _own_copy(tmp_path)
    bad = tmp_path / f"traj{TRIAL}_joint_states.csv"
    _set_cell(bad, 7, "axis_c_pos", "nan")
    with pytest.raises(ValueError, match=f"{bad}: line 7, column 'axis_c_pos': nan is not a finite number"):
        pr.load_trial(spec)
    # the same on the row-by-row path (a missing value elsewhere makes the file irregular)
    _set_cell(bad, 3, "axis_b_vel", "")
    with pytest.raises(ValueError, match=f"{bad}: line 7, column 'axis_c_pos'"):
        pr.load_trial(spec)


def test_implausible_trial_values_are_refused_naming_line_and_column(tmp_path):
    spec = _own_copy(tmp_path)
    imu, mocap = tmp_path / f"traj{TRIAL}_imu.csv", tmp_path / f"traj{TRIAL}_mocap.csv"
    _set_cell(imu, 4, "time_secs", "1e300")      # would ask for 1e302 comparison samples
    with pytest.raises(ValueError, match=f"{imu}: line 4, column 'time_secs'.*within"):
        pr.load_trial(spec)
    _own_copy(tmp_path)
    _set_cell(mocap, 9, "w_ori", "0")            # not a unit quaternion
    with pytest.raises(ValueError, match=f"{mocap}: line 9: the quaternion .* has norm"):
        pr.load_trial(spec)


def test_cli_reports_a_damaged_trial_file_without_a_traceback(tmp_path, capsys):
    trial_dir = tmp_path / "trial"
    trial_dir.mkdir()
    spec = _own_copy(trial_dir, gz=True)
    bad = trial_dir / f"traj{TRIAL}_mocap.csv.gz"
    bad.write_bytes(bad.read_bytes()[:5000])
    assert main(["experiment", "pool-replay", "--trial", spec, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "Traceback" not in err and not (tmp_path / "out").exists()


@requires_native
def test_a_long_replay_returns_to_python_between_foreign_calls(monkeypatch):
    """Ctrl-C is raised by Python between two foreign calls: a replay runs in calls of at most
    CALL_STEPS plant steps per thread, never in one call as long as the trials."""
    lib = replay_compiled.library()
    calls = []

    class Counting:
        def urvm_replay_run_batch(self, *args):
            calls.append(args[3])                     # nstep of this call
            return lib.urvm_replay_run_batch(*args)

    monkeypatch.setattr(replay_compiled, "library", lambda: Counting())
    monkeypatch.setattr(replay_compiled, "CALL_STEPS", 150)
    pr.replay_many(["_alt_001-0", "_alt_011-0"], threads=2, duration=0.6)
    assert len(calls) >= 600 // 150 and max(calls) <= 150
