"""ROS 2 bags as trials: a bag written from a shipped CSV trial with rosbags' writer reads back as the
CSV's Trial (MCAP and sqlite3: every value bit for bit, the times to the nanosecond a ROS stamp holds;
the CSV has 10 decimals), a fit on it equals the fit on the CSV, and bad topic maps and bags are refused
with errors naming what is wrong."""
from dataclasses import fields

import numpy as np
import pytest

from urvm_mj.experiments import pool_replay as pr

pytest.importorskip("rosbags")
pytest.importorskip("yaml")
from urvm_mj.identify import bags  # noqa: E402

TRIAL = "_alt_008-1"
T0_NS = 1_700_000_000 * 10**9
TOPICS = """\
imu: /imu
joint_states: /joint_states
pose: /pose
joints: [axis_e, axis_d, axis_c, axis_b]
joint_offsets: [3.07, 0.0, 0.0, 2.879]
t0: 1700000000
"""


def _write(folder, tid=TRIAL, storage="mcap"):
    """The shipped CSV trial as a bag, from the raw CSV columns (not from the Trial)."""
    imu = pr.read_csv(pr.DATA, f"traj{tid}_imu", ["time_secs", "w_ori", "x_ori", "y_ori", "z_ori",
                                                    "x_angvel", "y_angvel", "z_angvel"])
    js = pr.read_csv(pr.DATA, f"traj{tid}_joint_states",
                      ["time_secs"] + [f"axis_{a}_pos" for a in pr.JOINT_AXES])
    mc = pr.read_csv(pr.DATA, f"traj{tid}_mocap",
                      ["time_secs", "x_pose", "y_pose", "z_pose", "w_ori", "x_ori", "y_ori", "z_ori"])
    col = lambda d, ks: np.column_stack([d[k] for k in ks])  # noqa: E731
    bags.write_bag(folder / tid, storage=storage, t0_ns=T0_NS, joints=[f"axis_{a}" for a in pr.JOINT_AXES],
                   imu=(imu["time_secs"], col(imu, ("w_ori", "x_ori", "y_ori", "z_ori")),
                        col(imu, ("x_angvel", "y_angvel", "z_angvel"))),
                   joint_states=(js["time_secs"], col(js, [f"axis_{a}_pos" for a in pr.JOINT_AXES])),
                   pose=(mc["time_secs"], col(mc, ("x_pose", "y_pose", "z_pose")),
                         col(mc, ("w_ori", "x_ori", "y_ori", "z_ori"))))
    (folder / bags.TOPICS).write_text(TOPICS)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_bag_written_from_the_csv_reads_back_as_the_same_trial(tmp_path, storage):
    _write(tmp_path, storage=storage)
    assert bags.is_bag_folder(tmp_path)
    got = bags.load_folder(tmp_path)
    assert list(got) == [TRIAL]
    want = pr.load_trial(TRIAL)
    for f in fields(pr.Trial):
        if f.name in ("folder", "start_time"):
            continue
        a, b = getattr(got[TRIAL], f.name), getattr(want, f.name)
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape, f.name
            if f.name.endswith("_t"):       # ROS time: integer nanoseconds
                assert np.max(np.abs(a - b)) <= 0.5e-9 + 1e-15 * np.max(np.abs(b)), f.name
            else:
                assert a.tobytes() == b.tobytes(), f.name
        else:
            assert a == b, f.name


def test_a_fit_on_the_bag_equals_the_fit_on_the_csv(tmp_path):
    from urvm_mj.identify import identify
    _write(tmp_path)
    short = {}
    for name, tr in (("csv", pr.load_trial(TRIAL)), ("bag", bags.load_folder(tmp_path)[TRIAL])):
        keep = tr.imu_t <= 1.5
        short[name] = pr.Trial(tr.id, tr.folder, tr.imu_t[keep], tr.imu_quat[keep], tr.gyro[keep], tr.joint_t,
                               tr.q, tr.mocap_t, tr.mocap_pos, tr.mocap_quat, 0.0)
    fits = {k: identify(pr.shipped_mjcf(), [t], params=["imu:pitch"], max_nfev=2, bootstrap=0)
            for k, t in short.items()}
    # the sub-nanosecond digits of the CSV times are all that differ
    np.testing.assert_allclose(fits["bag"].values, fits["csv"].values, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(fits["bag"].sigma, fits["csv"].sigma, rtol=1e-6)
    assert fits["csv"].fitted == fits["bag"].fitted == ["imu:pitch"]


def test_topic_map_errors_name_the_key(tmp_path):
    p = tmp_path / bags.TOPICS
    for text, words in (("imu: /imu\njoints: [a]\n", "'joint_states' is required"),
                        (TOPICS + "colour: red\n", "unknown keys ['colour']"),
                        (TOPICS.replace("[3.07, 0.0, 0.0, 2.879]", "[1, 2]"), "2 numbers for 4 joints"),
                        (TOPICS + "frame: sideways\n", "frame must be z_up or z_down"),
                        ("- just a list\n", "must map keys")):
        p.write_text(text)
        with pytest.raises(ValueError) as e:
            bags.read_topics(p)
        assert words in str(e.value) and str(p) in str(e.value)


def test_a_bag_without_a_mapped_topic_or_joint_is_refused(tmp_path):
    _write(tmp_path)
    (tmp_path / bags.TOPICS).write_text(TOPICS.replace("/pose", "/mocap/pose"))
    with pytest.raises(ValueError, match=r"topics \['/mocap/pose'\] not in it"):
        bags.load_folder(tmp_path)
    (tmp_path / bags.TOPICS).write_text(TOPICS.replace("axis_b]", "wrist]"))
    with pytest.raises(ValueError, match=r"has no joint \['wrist'\]"):
        bags.load_folder(tmp_path)


@pytest.mark.slow
def test_cli_fits_a_folder_of_bags(tmp_path, capsys):
    import json

    from urvm_mj import cli
    _write(tmp_path / "bags")
    code = cli.main(["identify", "--trials", str(tmp_path / "bags"), "--params", "imu:pitch",
                     "--max-nfev", "1", "--bootstrap", "0", "--quiet", "--out", str(tmp_path / "out")])
    io = capsys.readouterr()
    assert code == 0, io.err
    fit = json.loads((tmp_path / "out" / "identify" / "fit.json").read_text())
    assert fit["train"] == [TRIAL] and fit["validate"] == [] and fit["resting"] == []
