"""Synthetic recovery: trials simulated with known perturbed parameters plus IMU-like noise are fitted
back within 2 sigma, and over 20 noise seeds the 2-sigma intervals cover the truth in >= 90 % of the
cases; the same inputs give the same fit bit for bit (whatever the thread count)."""
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from urvm_mj.experiments import pool_replay as pr

pytest.importorskip("scipy")
from urvm_mj.identify import ModelSource, identify, report  # noqa: E402
from urvm_mj.identify.residuals import rotation  # noqa: E402

TRIALS = ("_alt_001-0", "_alt_009-1")
WINDOW = 2.5                      # s of each trial: short, the fit stays cheap
NOISE = np.radians(0.02)          # white IMU roll/pitch noise
PARAMS = ["vehicle:buoyancy_center:x", "vehicle:buoyancy_center:y"]
TRUTH = np.array([0.008774782785 + 4e-4, 0.001845759808 - 3e-4])   # the file's values + 0.4 / -0.3 mm


def _cut(trial, T):
    keep = trial.imu_t <= T + 0.1
    return replace(trial, imu_t=trial.imu_t[keep], imu_quat=trial.imu_quat[keep], gyro=trial.gyro[keep])


@pytest.fixture(scope="module")
def truth_runs():
    """The truth model's replay of each (cut) trial: attitude and body rates on the 50 Hz grid."""
    src = ModelSource(pr.shipped_mjcf())
    xml = src.xml(src.select(PARAMS), TRUTH)
    trials = [_cut(pr.load_trial(t), WINDOW) for t in TRIALS]
    return [(tr, sim) for tr, (sim, _, _) in zip(trials, pr.replay_many(trials, mjcf=xml, duration=WINDOW))]


def _synthetic(truth_runs, seed):
    """The trials as an IMU would have logged the truth: its attitude with white roll/pitch noise."""
    rng = np.random.default_rng(seed)
    C = np.diag([1.0, -1.0, -1.0])
    out = []
    for tr, sim in truth_runs:
        rpy = sim["eta"][:, 3:6].copy()
        rpy[:, :2] += rng.normal(0.0, NOISE, (len(rpy), 2))
        R = C @ rotation(rpy) @ C                      # our frames -> the dataset's z up
        quat = np.empty((len(R), 4))
        for k, r in enumerate(R):
            mujoco.mju_mat2Quat(quat[k], r.ravel())
        out.append(replace(tr, imu_t=sim["t"].copy(), imu_quat=pr.continuous(quat),
                           gyro=sim["nu"][:, 3:6] @ C.T))
    return out


def _fit(trials, **kw):
    return identify(pr.shipped_mjcf(), trials, params=PARAMS, bootstrap=0, max_nfev=8, **kw)


@pytest.mark.slow
def test_synthetic_trials_are_fitted_back_within_two_sigma(truth_runs):
    fit = _fit(_synthetic(truth_runs, 0))
    assert fit.fitted == PARAMS and not fit.flagged
    err = np.abs(fit.values - TRUTH)
    assert np.all(err <= 2 * fit.sigma), (fit.values, TRUTH, fit.sigma)
    # and the data, not the prior, decided: the intervals are far tighter than the prior's 5 mm
    assert np.all(fit.sigma < 0.1 * np.array([p.sigma for p in fit.params]))
    # the fitted model is better on its own training data than the file's
    s = fit.summary()
    assert s["train_pitch_rmse_deg_after"] < s["train_pitch_rmse_deg_before"]


@pytest.mark.slow
def test_two_sigma_intervals_cover_the_truth_over_20_seeds(truth_runs):
    inside = []
    for seed in range(20):
        fit = _fit(_synthetic(truth_runs, seed))
        assert fit.fitted == PARAMS
        inside += list(np.abs(fit.values - TRUTH) <= 2 * fit.sigma)
    print(f"2-sigma coverage {np.mean(inside):.3f} over {len(inside)} intervals")
    assert np.mean(inside) >= 0.9


@pytest.mark.slow
def test_the_same_inputs_give_the_same_fit_bit_for_bit(truth_runs):
    trials = _synthetic(truth_runs, 3)
    kw = dict(params=["vehicle:buoyancy_center:x", "imu:pitch"], max_nfev=2, bootstrap=20, seed=5)
    a = identify(pr.shipped_mjcf(), trials, **kw, threads=1)
    b = identify(pr.shipped_mjcf(), trials, **kw, threads=2)
    for f in ("values", "sigma", "sigma_gn", "sigma_bootstrap", "correlation"):
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    ja, jb = report.as_json(a), report.as_json(b)
    ja.pop("wall_s"), jb.pop("wall_s")
    assert ja == jb
    assert a.identified_xml == b.identified_xml
