"""What is compared: measured minus simulated roll and pitch (IMU) and, if asked, position (mocap), on
the replay's 50 Hz grid, weighted by the sensors' noise as estimated from the data; and the resting
attitude of the baseline recordings against the model's static equilibrium (docs/identify.md,
"Residuals").

The IMU mount rotation and the per-trial time offsets are applied to the *measurement*
(``corrected_trial``): the replay starts from the measured attitude, so a mount offset changes the
initial state as well as the comparison, and correcting the measurement does both at once.
"""
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from ..experiments import pool_replay as pr
from ..model import URVM
from ..state import euler_to_quat

CHANNELS = ("roll", "pitch", "x", "y", "z")
DEFAULT_CHANNELS = ("roll", "pitch")
# The three resting recordings agree to 0.14 deg in roll and 0.23 deg in pitch (docs/platform.md): the
# uncertainty of one recording's mean attitude as evidence of the equilibrium.
REST_SIGMA = np.radians(0.1)
BASELINES = ("baseline1", "baseline2", "baseline3")


# -- the measurement, corrected --------------------------------------------------------------------
def _qmul(a, b):
    w1, x1, y1, z1 = np.moveaxis(np.asarray(a, float), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)


def mount_quaternion_zup(roll, pitch):
    """The mount M = Ry(pitch) Rx(roll) (ZYX angles, yaw 0) of our (FRD) frames as the dataset's z-up
    quaternion: C M C = Ry(-pitch) Rx(roll) (C = diag(1, -1, -1) turns a rotation about y into its
    inverse)."""
    qx = np.array([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0])
    qy = np.array([np.cos(pitch / 2), 0.0, -np.sin(pitch / 2), 0.0])
    return _qmul(qy, qx)


def corrected_trial(trial, *, imu_roll=0.0, imu_pitch=0.0, time_offset=0.0):
    """The trial as the vehicle body saw it: IMU attitude R_imu M^T (and gyro M w) for the mount M,
    IMU and mocap times minus ``time_offset``. The unchanged trial itself when all are 0."""
    if imu_roll == 0.0 and imu_pitch == 0.0 and time_offset == 0.0:
        return trial
    quat, gyro = trial.imu_quat, trial.gyro
    if imu_roll != 0.0 or imu_pitch != 0.0:
        qm = mount_quaternion_zup(imu_roll, imu_pitch)
        quat = _qmul(quat, qm * np.array([1.0, -1.0, -1.0, -1.0]))
        gyro = gyro @ pr.quat_to_matrix(qm).T
    return replace(trial, imu_quat=quat, gyro=gyro, imu_t=trial.imu_t - time_offset,
                   mocap_t=trial.mocap_t - time_offset)


# -- sensor noise --------------------------------------------------------------------------------
def _highpass_sigma(x):
    """White-noise sigma of a sampled signal from its second differences (var = 6 sigma^2), robust
    (median absolute deviation): the motion itself, smooth at these rates, hardly enters."""
    d = np.diff(np.asarray(x, float), 2, axis=0)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    return 1.4826 * mad / np.sqrt(6.0)


def sensor_noise(trials, baselines=()):
    """{channel: sigma} (rad, m): IMU roll/pitch from the resting recordings when given (nothing moves
    there), else from the trials; mocap position from the trials. High-pass estimates on the raw samples."""
    out = {}
    src = list(baselines) if baselines else list(trials)
    rp = np.concatenate([_highpass_sigma(pr.rpy(pr.z_down(pr.quat_to_matrix(t.imu_quat))))[None, :2]
                         for t in src])
    out["roll"], out["pitch"] = (float(v) for v in np.median(rp, axis=0))
    pos = np.concatenate([_highpass_sigma(t.mocap_pos)[None] for t in trials]) if trials else None
    for i, a in enumerate("xyz"):
        out[a] = float(np.median(pos[:, i])) if pos is not None else float("nan")
    for k, v in out.items():
        if not (np.isfinite(v) and v > 0) and (k in ("roll", "pitch") or trials):
            raise ValueError(f"sensor noise of {k} estimated as {v} from the data: the recordings are "
                             f"constant or too short; give noise={{'{k}': sigma}}")
    return out


# -- trial residuals -------------------------------------------------------------------------------
def trial_residual(sim, n, channels, noise):
    """(len(channels), n) weighted residuals measured - simulated of one replay (its first n samples)."""
    rows = []
    for c in channels:
        if c in ("roll", "pitch"):
            i = 0 if c == "roll" else 1
            d = sim["rpy_measured"][:n, i] - sim["eta"][:n, 3 + i]
        else:
            i = "xyz".index(c)
            d = sim["position_measured"][:n, i] - sim["eta"][:n, i]
        if len(d) != n:
            raise RuntimeError(f"replay returned {len(d)} samples, {n} expected")
        rows.append(d / noise[c])
    return np.array(rows)


def correlation_time(r):
    """Integrated autocorrelation time (samples) of a residual series: 1 + 2 sum of its autocorrelation
    up to the first negative value. n / tau is the number of effectively independent samples. The
    autocorrelation is about zero, not about the series' mean: a residual that is one constant bias over
    the trial is one sample of evidence, not n."""
    r = np.asarray(r, float)
    n = len(r)
    if n < 4 or not np.any(r):
        return 1.0
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    ac = ac / ac[0]
    neg = np.nonzero(ac[1:] < 0)[0]
    stop = neg[0] + 1 if neg.size else n
    return float(max(1.0, 1.0 + 2.0 * np.sum(ac[1:stop])))


# -- the resting recordings ----------------------------------------------------------------------
@dataclass(frozen=True)
class Resting:
    """A resting recording: the mean measured attitude (our roll, pitch; rad) and the stowed arm q."""
    name: str
    rpy: np.ndarray
    q: np.ndarray
    imu_quat: np.ndarray      # the raw z-up quaternions (for the noise estimate)


def load_resting(folder, names=BASELINES):
    """The resting recordings ``<name>_{imu,joint_states}.csv[.gz]`` of ``folder`` that exist."""
    out = []
    for name in names:
        if not any((folder / f"{name}_imu{ext}").is_file() for ext in (".csv", ".csv.gz")):
            continue
        imu = pr.read_csv(folder, f"{name}_imu", ["time_secs", "w_ori", "x_ori", "y_ori", "z_ori"])
        js = pr.read_csv(folder, f"{name}_joint_states",
                          ["time_secs"] + [f"axis_{a}_pos" for a in pr.JOINT_AXES])
        quat = pr.continuous(np.column_stack([imu[k] for k in ("w_ori", "x_ori", "y_ori", "z_ori")]))
        q = np.column_stack([js[f"axis_{a}_pos"] for a in pr.JOINT_AXES]).mean(axis=0) - pr.JOINT_OFFSETS
        out.append(Resting(name, pr.rpy(pr.z_down(pr.quat_to_matrix(quat))).mean(axis=0), q, quat))
    return out


def resting_measured(rest, imu_roll=0.0, imu_pitch=0.0):
    """A recording's mean attitude (roll, pitch) corrected for the IMU mount (as ``corrected_trial``)."""
    return pr.rpy(rotation(rest.rpy) @ rotation([imu_roll, imu_pitch, 0.0]).T)[:2]


def imu_reading(rpy, imu_roll=0.0, imu_pitch=0.0):
    """Roll and pitch an IMU turned by the mount would read on a body at ZYX angles ``rpy`` (..., 3)."""
    return pr.rpy(rotation(rpy) @ rotation([imu_roll, imu_pitch, 0.0]))[..., :2]


def rotation(rpy):
    """R = Rz(yaw) Ry(pitch) Rx(roll) of ZYX angles (..., 3) (the inverse of ``pool_replay.rpy``)."""
    r, p, y = np.moveaxis(np.asarray(rpy, float), -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def equilibrium(mjcf_xml, q, x0=(0.0, 0.0)):
    """The hydrostatic equilibrium (our ZYX roll, pitch; yaw 0) of the model at joint angles q: the
    moment of gravity and buoyancy about the system's centre of mass vanishes (Newton on 2 angles;
    the same balance as tests/plant/test_bluerov2.py::test_static_equilibrium_matches_the_resting_vehicle)."""
    m = mujoco.MjModel.from_xml_string(mjcf_xml)
    d = mujoco.MjData(m)
    desc = URVM.from_mjcf(mjcf_xml)
    hyd = {b.name: b.hydro for b in [desc.vehicle, *desc.links]}
    bodies = [(b, hyd[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)]) for b in range(1, m.nbody)]
    g = m.opt.gravity[2]

    def moment(x):
        d.qpos[:3] = 0
        d.qpos[3:7] = euler_to_quat(np.array([x[0], x[1], 0.0]))
        d.qpos[7:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        com = d.subtree_com[1]
        M = np.zeros(3)
        for b, h in bodies:
            M += np.cross(d.xipos[b] - com, [0, 0, m.body_mass[b] * g])
            if h is not None:
                cb = d.xpos[b] + d.xmat[b].reshape(3, 3) @ h.buoyancy_center
                M += np.cross(cb - com, [0, 0, -h.displaced_mass * g])
        return M[:2]

    x = np.array(x0, float)
    for _ in range(40):
        f = moment(x)
        if np.max(np.abs(f)) < 1e-12:
            break
        J = np.column_stack([(moment(x + e) - f) / 1e-7 for e in np.eye(2) * 1e-7])
        x = x - np.linalg.solve(J, f)
    if not np.max(np.abs(moment(x))) < 1e-8:
        raise ValueError(f"no static equilibrium found at q = {q} (moment {moment(x)} N m): the model is not "
                         f"hydrostatically stable there")
    return x
