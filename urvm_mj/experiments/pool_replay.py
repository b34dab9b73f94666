"""pool-replay: the BlueROV2 + Reach Alpha 5 of the Hinsdale 2023 pool trials (mjcf/bluerov2-alpha5.xml),
free-floating with its thrusters off, replayed from the measured joint angles and compared with the
measured roll and pitch (docs/platform.md).

Per trial ``DIR/ID`` (DIR holds ``traj<ID>_{imu,joint_states,mocap}.csv[.gz]`` and ``metadata_<ID>.yml``
as in the dataset; a bare ID is one of the shipped trials in ``urvm_mj/data/hinsdale-2023/trials``):

* initial state at t = 0: attitude = the IMU quaternion averaged over t = -0.03 ... 0.03 s (their
  ``get_initial_conditions``), angular velocity = the gyro averaged there (they set it to 0), linear
  velocity = mean central difference of the mocap position over 0 ... 0.1 s, rotated into the body
  with the mocap's own attitude (they rotate it with the IMU's, whose yaw reference differs), joint
  angles = the measured ones at t = 0 with the logged-axis offsets (docs/platform.md);
* the arm: ``JointServo`` (urvm_mj.control.servo) drives each joint to the measured angle, linearly
  interpolated at every plant step; the target rate is the measured angle's difference over
  +-REF_RATE_HALF_WINDOW s (the logged ``axis_*_vel`` are too noisy to use);
* the vehicle is free: no thrusters, no tether;
* compared on the authors' RMSE window and grid (DATASET.md section 8): t_k = 0, 0.02, ... < the last
  IMU time, the IMU quaternion interpolated component-wise and turned into ZYX angles.

Frames: the dataset is z up (FLU body, z-up world); everything here is z down: R' = C R C with
C = diag(1, -1, -1), i.e. roll' = roll, pitch' = -pitch, yaw' = -yaw. The simulated world is the IMU's
(heading included); measured positions come from the mocap, mapped into it by the rotation between
the two sensors' attitudes at t = 0.
"""
import csv
import gzip
import io
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import vector
from ..control.servo import JointServo
from ..model import URVM, Data, Model, crba
from ..plant import Plant
from ..records import ExperimentResult
from ..resources import mjcf_path
from ..state import State

DATA = Path(__file__).resolve().parent.parent / "data" / "hinsdale-2023" / "trials"
MJCF_NAME = "bluerov2-alpha5.xml"
ALT_TRIALS = ("_alt_001-0", "_alt_001-1", "_alt_001-2", "_alt_002-0", "_alt_002-1", "_alt_008-1",
              "_alt_008-2", "_alt_009-0", "_alt_009-1", "_alt_011-0", "_alt_011-1", "_alt_011-2")
# The authors' simulator against the IMU on the same window (BASELINES.md section 4, from their
# saved output data/sim_trajs): reference numbers for the summary, not used in any computation.
AUTHORS_PITCH_RMSE_DEG = {"_alt_001-0": 2.72, "_alt_001-1": 1.97, "_alt_001-2": 2.43, "_alt_002-0": 3.35,
                          "_alt_002-1": 2.39, "_alt_008-1": 1.43, "_alt_008-2": 2.25, "_alt_009-0": 3.87,
                          "_alt_009-1": 3.02, "_alt_011-0": 1.87, "_alt_011-1": 2.03, "_alt_011-2": 1.60}
# logged encoder axis -> our joint (base, shoulder, elbow, wrist): q = axis - offset (MAIN:115-118)
JOINT_AXES = ("e", "d", "c", "b")
JOINT_OFFSETS = np.array([3.07, 0.0, 0.0, 2.879])
JOINT_NAMES = ("base", "shoulder", "elbow", "wrist")
# URDF efforts (URDF:123-240): 9 N m on base, shoulder, elbow; 5 N m on the wrist
TORQUE_LIMITS = np.array([9.0, 9.0, 9.0, 5.0])
# Wu (2018) linear vehicle drag [X_u Y_v Z_w K_p M_q N_r] on the components the names intend (HW:51-54)
WU_LINEAR_DRAG = (4.03, 6.22, 5.18, 0.07, 0.07, 0.07)
SERVO_HZ = 10.0
REF_RATE_HALF_WINDOW = 0.05
GRID = 0.02            # the authors' 50 Hz comparison grid
C = np.diag([1.0, -1.0, -1.0])


def shipped_mjcf():
    return mjcf_path(MJCF_NAME)


# -- the dataset ------------------------------------------------------------------------------------
def _read_csv(folder, stem, columns):
    """{column: array} of ``folder/stem.csv`` or ``.csv.gz``; rows with a missing value are dropped
    (as their YAMLF:54-78)."""
    for path in (folder / f"{stem}.csv", folder / f"{stem}.csv.gz"):
        if path.is_file():
            break
    else:
        raise FileNotFoundError(f"trial file {folder / stem}.csv (or .csv.gz) not found")
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rb") as raw:
        rows = list(csv.DictReader(io.TextIOWrapper(raw, encoding="utf-8", newline="")))
    missing = [c for c in columns if rows and c not in rows[0]]
    if not rows or missing:
        why = f"columns {missing} missing (has {list(rows[0])})" if rows else "no rows"
        raise ValueError(f"{path}: {why}")
    keep = [r for r in rows if all(r[c] not in ("", None) for c in columns)]
    try:
        out = {c: np.array([float(r[c]) for r in keep]) for c in columns}
    except ValueError as e:
        raise ValueError(f"{path}: a value is not a number ({e})") from None
    t = out[columns[0]]
    if t.size < 2 or not np.all(np.isfinite(np.column_stack(list(out.values())))):
        raise ValueError(f"{path}: needs >= 2 complete finite rows, got {t.size}")
    order = np.argsort(t, kind="stable")
    return {c: v[order] for c, v in out.items()}


@dataclass(frozen=True)
class Trial:
    """One trial's measurements, as logged (z up, FLU body, quaternions w x y z)."""
    id: str
    folder: Path
    imu_t: np.ndarray
    imu_quat: np.ndarray
    gyro: np.ndarray
    joint_t: np.ndarray
    q: np.ndarray          # our joint coordinates (offsets applied)
    mocap_t: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    start_time: float

    @property
    def t_end(self):
        return float(self.imu_t[-1])


def trial_location(spec):
    """(folder, ID) of ``DIR/ID`` or a shipped trial's bare ID."""
    p = Path(spec)
    if not any(sep in str(spec) for sep in ("/", os.sep)):
        if str(spec) not in shipped_trials():
            raise ValueError(f"trial {spec!r}: not a shipped trial ({', '.join(shipped_trials())}); give "
                             f"DIR/ID for a trial folder of your own")
        return DATA, str(spec)
    if not p.parent.is_dir():
        raise FileNotFoundError(f"trial {spec!r}: folder {p.parent} not found")
    return p.parent, p.name


def shipped_trials():
    return sorted(f.name[len("metadata_"):-len(".yml")] for f in DATA.glob("metadata_*.yml"))


def _start_time(folder, tid):
    path = folder / f"metadata_{tid}.yml"
    if not path.is_file():
        return float("nan")
    for line in path.read_text().splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "start_time":
            return float(value)
    raise ValueError(f"{path}: no start_time")


def load_trial(spec) -> Trial:
    folder, tid = trial_location(spec)
    imu = _read_csv(folder, f"traj{tid}_imu",
                    ["time_secs", "w_ori", "x_ori", "y_ori", "z_ori", "x_angvel", "y_angvel", "z_angvel"])
    js = _read_csv(folder, f"traj{tid}_joint_states", ["time_secs"] + [f"axis_{a}_pos" for a in JOINT_AXES])
    mc = _read_csv(folder, f"traj{tid}_mocap",
                   ["time_secs", "x_pose", "y_pose", "z_pose", "w_ori", "x_ori", "y_ori", "z_ori"])
    quat = lambda d: _continuous(np.column_stack([d[k] for k in ("w_ori", "x_ori", "y_ori", "z_ori")]))  # noqa: E731
    q = np.column_stack([js[f"axis_{a}_pos"] for a in JOINT_AXES]) - JOINT_OFFSETS
    return Trial(tid, folder, imu["time_secs"], quat(imu),
                 np.column_stack([imu[k] for k in ("x_angvel", "y_angvel", "z_angvel")]),
                 js["time_secs"], q, mc["time_secs"],
                 np.column_stack([mc[k] for k in ("x_pose", "y_pose", "z_pose")]), quat(mc),
                 _start_time(folder, tid))


def _continuous(quat):
    """q and -q are one rotation; component-wise interpolation needs neighbours in one hemisphere, so
    a sample is flipped when it points away from the previous one (a no-op on the shipped trials)."""
    flips = np.concatenate(([False], np.einsum("ij,ij->i", quat[1:], quat[:-1]) < 0))
    return quat * np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)[:, None]


# -- attitude -------------------------------------------------------------------------------------
def quat_to_matrix(qw):
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) w x y z (normalised first)."""
    q = np.asarray(qw, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def z_down(R):
    """A z-up body-to-world rotation (FLU body) as ours (FRD body, z-down world): C R C."""
    return C @ R @ C


def rpy(R):
    """ZYX angles (roll, pitch, yaw) of rotations (..., 3, 3): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    R = np.asarray(R)
    return np.stack([np.arctan2(R[..., 2, 1], R[..., 2, 2]),
                     -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0)),
                     np.arctan2(R[..., 1, 0], R[..., 0, 0])], -1)


def interp_rows(t_src, values, t):
    """Each column of ``values`` linearly interpolated at ``t`` (end values held outside)."""
    return np.column_stack([np.interp(t, t_src, v) for v in np.asarray(values).T])


def attitude(t_src, quat, t):
    """Our (z-down) rotation matrices at ``t`` from a logged quaternion series: component-wise linear
    interpolation (theirs, DATASET.md section 8), then normalised."""
    return z_down(quat_to_matrix(interp_rows(t_src, quat, t)))


def initial_attitude(t_src, quat):
    """Their initial attitude: the mean of the interpolated quaternion at t = -0.03 ... 0.03 s."""
    return z_down(quat_to_matrix(interp_rows(t_src, quat, np.arange(-3, 4) * 0.01).mean(axis=0)))


def grid(trial):
    """The authors' comparison grid: 0, 0.02, ... < the last IMU time."""
    return np.arange(int(np.ceil(trial.t_end / GRID))) * GRID


def rmse(a, b):
    d = np.asarray(a, float) - np.asarray(b, float)
    return float(np.sqrt(np.mean(d * d)))


def measured(trial, t):
    """The measured motion on ``t`` in our frames: rpy from the IMU (and the mocap), position from the
    mocap mapped into the IMU's world, joint angles."""
    R_imu = attitude(trial.imu_t, trial.imu_quat, t)
    R_mc = attitude(trial.mocap_t, trial.mocap_quat, t)
    R0_imu = initial_attitude(trial.imu_t, trial.imu_quat)
    R0_mc = initial_attitude(trial.mocap_t, trial.mocap_quat)
    W = R0_imu @ R0_mc.T                       # mocap world -> IMU world (the same body at t = 0)
    p = interp_rows(trial.mocap_t, trial.mocap_pos, t) @ C.T
    p0 = interp_rows(trial.mocap_t, trial.mocap_pos, np.arange(11) * 0.01).mean(axis=0) @ C.T
    pos = p0 + (p - p0) @ W.T
    return dict(rpy=rpy(R_imu), rpy_mocap=rpy(R_mc), position=pos, R=R_imu,
                q=interp_rows(trial.joint_t, trial.q, t))


def initial_state(trial):
    """(eta, nu, q, qd) at t = 0 (module docstring)."""
    R0 = initial_attitude(trial.imu_t, trial.imu_quat)
    ts = np.arange(-3, 4) * 0.01
    omega = C @ interp_rows(trial.imu_t, trial.gyro, ts).mean(axis=0)
    tp = np.arange(11) * 0.01
    p = interp_rows(trial.mocap_t, trial.mocap_pos, tp)
    v_world = ((p[2:] - p[:-2]) / 0.02).mean(axis=0)            # mocap world, z up
    R_mc = quat_to_matrix(interp_rows(trial.mocap_t, trial.mocap_quat, tp).mean(axis=0))
    v_body = C @ (R_mc.T @ v_world)
    eta = np.concatenate((p.mean(axis=0) @ C.T, rpy(R0)))
    q0 = interp_rows(trial.joint_t, trial.q, np.array([0.0]))[0]
    return eta, np.concatenate((v_body, omega)), q0, reference_rate(trial, np.array([0.0]))[0]


def reference_rate(trial, t):
    h = REF_RATE_HALF_WINDOW
    return (interp_rows(trial.joint_t, trial.q, t + h) - interp_rows(trial.joint_t, trial.q, t - h)) / (2 * h)


# -- the replay -----------------------------------------------------------------------------------
def joint_inertia(mjcf, q):
    """Diagonal of the arm's joint-space mass matrix (added mass included) on a welded vehicle at q:
    the servo's design inertia."""
    model = Model(URVM.from_mjcf(mjcf), fixed_base=True)
    H = crba(model, Data(model), State(q=np.asarray(q, float), qd=np.zeros(len(q))))
    return np.diag(H).copy()


def replay(spec, *, mjcf=None, backend=None, servo_hz=SERVO_HZ, duration=None, integrator="rk4",
           timestep=0.001, linear_drag=None, progress=False):
    """Replay one trial; returns (simulated case, measured case, metrics).

    ``linear_drag``: 6 coefficients [X_u Y_v Z_w K_p M_q N_r] (N s/m, N m s) of a linear vehicle drag
    -D nu at the vehicle origin, applied as an external wrench held over each step (our drag law is
    quadratic only, so the MJCF cannot carry Wu's linear terms, WU_LINEAR_DRAG); None: none (the model
    as the file describes it)."""
    trial = load_trial(spec) if not isinstance(spec, Trial) else spec
    lin = None if linear_drag is None else vector(linear_drag, 6, "linear_drag (N s/m, N m s)", nonneg=True)
    mjcf = shipped_mjcf() if mjcf is None else mjcf
    plant = Plant(mjcf, thrusters=False, integrator=integrator, timestep=timestep, backend=backend)
    if plant.n_joints != 4 or not plant.floating:
        raise ValueError(f"pool-replay needs the free-floating 4-joint BlueROV2 + Alpha 5 model, got "
                         f"{plant.n_joints} joints (floating: {plant.floating})")
    com = URVM.from_mjcf(mjcf).vehicle.com
    eta0, nu0, q0, qd0 = initial_state(trial)
    plant.set_state(t=0.0, eta=eta0, nu=nu0, q=q0, qd=qd0)
    dt = plant.timestep
    servo = JointServo.tuned(joint_inertia(mjcf, q0), servo_hz, TORQUE_LIMITS, dt=dt)
    t_grid = grid(trial)
    if duration is not None:
        t_grid = t_grid[t_grid <= duration + 1e-9]
    every = int(round(GRID / dt))
    if abs(every * dt - GRID) > 1e-12:
        raise ValueError(f"timestep {dt:g} s must divide the {GRID} s comparison grid")
    n_steps = (len(t_grid) - 1) * every
    t_steps = np.arange(n_steps + 1) * dt
    q_ref, qd_ref = interp_rows(trial.joint_t, trial.q, t_steps), reference_rate(trial, t_steps)
    rows = {k: [] for k in ("t", "eta", "nu", "q", "qd", "qpos", "tau")}
    tau = np.zeros(4)
    for k in range(n_steps + 1):
        s = plant.state
        tau = servo.torque(s.q, s.qd, q_ref[k], qd_ref[k])
        if k % every == 0:
            for key, v in (("t", s.t), ("eta", s.eta), ("nu", s.nu), ("q", s.q), ("qd", s.qd),
                           ("qpos", plant.data.qpos.copy()), ("tau", tau)):
                rows[key].append(np.array(v, copy=True))
        if k < n_steps:
            plant.step(tau=tau, wrench=None if lin is None else _at_com(-lin * s.nu, com))
        if progress and k % 5000 == 0:
            print(f"  {trial.id}: t = {k * dt:6.2f} / {n_steps * dt:.2f} s", file=sys.stderr, flush=True)
    sim = {k: np.array(v) for k, v in rows.items()}
    sim["eta"][:, 5] = np.unwrap(sim["eta"][:, 5])
    meas = measured(trial, t_grid)
    R0 = initial_attitude(trial.imu_t, trial.imu_quat)
    still = rpy(R0)
    sim.update(rpy_measured=meas["rpy"], rpy_mocap=meas["rpy_mocap"], position_measured=meas["position"],
               q_measured=meas["q"])
    qpos_meas = np.column_stack([meas["position"], _quats(meas["R"]), meas["q"]])
    ghost = {"t": t_grid, "qpos": qpos_meas, "eta": np.column_stack([meas["position"], meas["rpy"]]),
             "q": meas["q"]}
    deg = np.degrees
    m = {
        "pitch_rmse_deg": deg(rmse(sim["eta"][:, 4], meas["rpy"][:, 1])),
        "roll_rmse_deg": deg(rmse(sim["eta"][:, 3], meas["rpy"][:, 0])),
        "pitch_rmse_still_deg": deg(rmse(still[1], meas["rpy"][:, 1])),
        "roll_rmse_still_deg": deg(rmse(still[0], meas["rpy"][:, 0])),
        "pitch_rmse_vs_mocap_deg": deg(rmse(sim["eta"][:, 4], meas["rpy_mocap"][:, 1])),
        "roll_rmse_vs_mocap_deg": deg(rmse(sim["eta"][:, 3], meas["rpy_mocap"][:, 0])),
        "imu_pitch_std_deg": deg(float(np.std(meas["rpy"][:, 1]))),
        "imu_roll_std_deg": deg(float(np.std(meas["rpy"][:, 0]))),
        "joint_tracking_rmse_deg": deg(np.sqrt(np.mean((sim["q"] - meas["q"]) ** 2, axis=0))).tolist(),
        "max_abs_tau_Nm": np.max(np.abs(sim["tau"]), axis=0).tolist(),
        "window_s": [0.0, float(t_grid[-1])],
        "n_samples": int(len(t_grid)),
    }
    if trial.id in AUTHORS_PITCH_RMSE_DEG:
        m["authors_pitch_rmse_deg"] = AUTHORS_PITCH_RMSE_DEG[trial.id]
    return sim, ghost, {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in m.items()}


def _at_com(w, com):
    """A body-frame wrench at the vehicle origin as the same wrench at the CoM (the plant's input)."""
    return np.concatenate((w[:3], w[3:] - np.cross(com, w[:3])))


def _quats(R):
    """w x y z (w >= 0) of rotation matrices (N, 3, 3)."""
    out = np.empty((len(R), 4))
    for i, r in enumerate(R):
        w = np.sqrt(max(0.0, 1 + np.trace(r))) / 2
        if w > 1e-6:
            out[i] = (w, *(np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (4 * w)))
        else:   # 180 deg turns: the largest diagonal axis
            a = np.sqrt(np.maximum(0.0, (np.diag(r) + 1) / 2))
            j = int(np.argmax(a))
            v = r[:, j] + r[j, :]
            v[j] = 4 * a[j] ** 2
            out[i] = (0.0, *(v / (4 * a[j])))
    return out


SUMMARY_KEYS = ("pitch_rmse_deg", "roll_rmse_deg", "pitch_rmse_still_deg", "roll_rmse_still_deg",
                "pitch_rmse_vs_mocap_deg", "roll_rmse_vs_mocap_deg")


def simulate(*, trial=None, mjcf=None, backend=None, servo_hz=SERVO_HZ, duration=None, integrator="rk4",
             timestep=0.001, linear_drag=None, progress=True):
    """The pool-replay experiment over one or several trials (default: the 12 shipped ``_alt_``
    trials). Cases: ``<ID>`` (simulated, with the measured series on the same time base) and
    ``measured_<ID>`` (the measured vehicle, drawn as a ghost in the recording)."""
    specs = list(ALT_TRIALS) if trial is None else [trial] if isinstance(trial, (str, Path)) else list(trial)
    if not specs:
        raise ValueError("pool-replay: no trial given")
    trials = [load_trial(s) for s in specs]   # every trial read (and refused) before anything runs
    ids = [t.id for t in trials]
    if len(set(ids)) != len(ids):
        raise ValueError(f"pool-replay: trial IDs repeat: {ids}")
    cases, per = {}, {}
    model = None
    for tr in trials:
        if progress:
            print(f"  replaying {tr.id} ({tr.t_end:.1f} s)", file=sys.stderr, flush=True)
        sim, ghost, m = replay(tr, mjcf=mjcf, backend=backend, servo_hz=servo_hz, duration=duration,
                               integrator=integrator, timestep=timestep, linear_drag=linear_drag)
        cases[f"measured_{tr.id}"] = ghost
        cases[tr.id] = sim
        per[tr.id] = m
    model = Plant(shipped_mjcf() if mjcf is None else mjcf, thrusters=False, backend="python").model
    metrics = {k: float(np.mean([per[i][k] for i in ids])) for k in SUMMARY_KEYS}
    metrics.update({f"{k}_std": float(np.std([per[i][k] for i in ids], ddof=1)) if len(ids) > 1 else 0.0
                    for k in ("pitch_rmse_deg", "roll_rmse_deg")})
    metrics["n_trials"] = len(ids)
    metrics["per_trial"] = per
    moving = [i for i in ids if per[i]["imu_pitch_std_deg"] > 1.0]
    metrics["trials_pitch_below_half_still"] = [
        i for i in moving if per[i]["pitch_rmse_deg"] < 0.5 * per[i]["pitch_rmse_still_deg"]]
    metrics["trials_pitch_std_above_1deg"] = moving
    metrics["servo_hz"] = float(servo_hz)
    metrics["linear_drag"] = None if linear_drag is None else [float(x) for x in linear_drag]
    return ExperimentResult("pool-replay", cases, metrics, model=model,
                            info={"trials": ids, "summary": summary_table(metrics)})


def summary_table(metrics):
    """A markdown table of the per-trial and mean metrics."""
    per = metrics["per_trial"]
    head = ("| trial | pitch RMSE | no-rotation pitch | authors' pitch | roll RMSE | no-rotation roll | "
            "IMU pitch std |\n|---|---|---|---|---|---|---|")
    lines = [head]
    for i, m in per.items():
        a = m.get("authors_pitch_rmse_deg")
        lines.append(f"| {i} | {m['pitch_rmse_deg']:.2f} | {m['pitch_rmse_still_deg']:.2f} | "
                     f"{'' if a is None else f'{a:.2f}'} | {m['roll_rmse_deg']:.2f} | "
                     f"{m['roll_rmse_still_deg']:.2f} | {m['imu_pitch_std_deg']:.2f} |")
    auth = [m["authors_pitch_rmse_deg"] for m in per.values() if "authors_pitch_rmse_deg" in m]
    a = f"{np.mean(auth):.2f}" if auth else ""
    lines.append(f"| mean | {metrics['pitch_rmse_deg']:.2f} | {metrics['pitch_rmse_still_deg']:.2f} | {a} | "
                 f"{metrics['roll_rmse_deg']:.2f} | {metrics['roll_rmse_still_deg']:.2f} | |")
    return "All angles in degrees, against the IMU on the authors' window.\n\n" + "\n".join(lines) + "\n"


def figures(result, folder, plt):
    (folder / "summary.md").write_text(result.info["summary"])
    for tid in result.info["trials"]:
        c = result.case(tid)
        t = c["t"]
        fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for a, k, lab in zip(ax[:2], (0, 1), ("roll (deg)", "pitch (deg, z down: + nose up)")):
            a.plot(t, np.degrees(c["rpy_measured"][:, k]), "k", label="IMU")
            a.plot(t, np.degrees(c["rpy_mocap"][:, k]), color="0.6", lw=0.8, label="mocap")
            a.plot(t, np.degrees(c["eta"][:, 3 + k]), "C3", label="simulated")
            a.set_ylabel(lab); a.legend(loc="best", fontsize=8)
        for j in range(4):
            ax[2].plot(t, np.degrees(c["q_measured"][:, j]), color=f"C{j}", lw=2, alpha=0.4)
            ax[2].plot(t, np.degrees(c["q"][:, j]), color=f"C{j}", lw=0.8, label=JOINT_NAMES[j])
        ax[2].set_ylabel("joints (deg; thick: measured)"); ax[2].set_xlabel("t (s)"); ax[2].legend(fontsize=8)
        m = result.metrics["per_trial"][tid]
        ax[0].set_title(f"{tid}: pitch RMSE {m['pitch_rmse_deg']:.2f} deg (no rotation "
                        f"{m['pitch_rmse_still_deg']:.2f}), roll {m['roll_rmse_deg']:.2f} "
                        f"({m['roll_rmse_still_deg']:.2f})", fontsize=9)
        fig.tight_layout(); fig.savefig(folder / f"{tid}_attitude.png", dpi=100); plt.close(fig)
    ids = result.info["trials"]
    per = result.metrics["per_trial"]
    fig, ax = plt.subplots(figsize=(max(5, 0.7 * len(ids) + 2), 4))
    x = np.arange(len(ids))
    ax.bar(x - 0.27, [per[i]["pitch_rmse_deg"] for i in ids], 0.27, label="simulated")
    ax.bar(x, [per[i]["pitch_rmse_still_deg"] for i in ids], 0.27, label="no rotation")
    ax.bar(x + 0.27, [per[i].get("authors_pitch_rmse_deg", np.nan) for i in ids], 0.27, label="authors' sim")
    ax.set_xticks(x); ax.set_xticklabels(ids, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("pitch RMSE vs IMU (deg)"); ax.legend(fontsize=8)
    fig.tight_layout(); fig.savefig(folder / "pitch_rmse_summary.png", dpi=100); plt.close(fig)
