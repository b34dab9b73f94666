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
import math
import os
import sys
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..checks import scalar, vector
from ..control.servo import JointServo
from ..loop import replay as replay_compiled
from ..model import URVM, Data, Model, crba
from ..plant import Plant, SimulationDiverged
from ..records import ExperimentResult
from ..resources import mjcf_path
from ..resources import shipped_mjcf as shipped_mjcf_names
from ..state import State, free_joint_to_fossen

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
# Plausibility bounds of the logged values (far beyond any pool trial; they keep a damaged file from
# overflowing the replay or asking it for years of steps): |time| in s, |gyro| in rad/s, |joint| in
# rad, |position| in m; a logged quaternion is a unit one to QUAT_NORM_TOL.
LIMITS = {"time_secs": 3600.0, "angvel": 100.0, "axis": 100.0, "pose": 1000.0}
QUAT_NORM_TOL = 1e-3


def _limit(column):
    return next((v for k, v in LIMITS.items() if k in column), None)


def _read_text(path):
    """The text of a plain or gzipped csv file; a file that is not one is refused naming it and what
    is wrong (not UTF-8 text, a damaged gzip stream)."""
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rb") as raw:
            return raw.read().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 csv text ({e})") from None
    except (EOFError, gzip.BadGzipFile, zlib.error) as e:
        raise ValueError(f"{path}: damaged gzip file ({type(e).__name__}: {e})") from None


def _read_rows(path, text):
    """The header and the rows ({column: text}) of csv ``text``."""
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        return reader.fieldnames, list(reader)
    except csv.Error as e:
        raise ValueError(f"{path}: not a readable csv file ({e})") from None


def _fast_table(text, columns):
    """The columns of a regular numeric csv (a header line, then only complete rows of numbers) with
    numpy's parser, or None for anything else (then ``_read_csv_file`` reads it row by row)."""
    head, _, body = text.partition("\n")
    names = head.rstrip("\r").split(",")
    if not body.strip() or any(names.count(c) != 1 for c in columns) or '"' in text or "\r" in body:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")     # numpy warns, not raises, on some malformed input
            table = np.loadtxt(io.StringIO(body), delimiter=",", usecols=[names.index(c) for c in columns],
                               ndmin=2, comments=None, dtype=float)
    except (ValueError, Warning):
        return None
    return table if table.shape[0] == body.count("\n") + (not body.endswith("\n")) else None


def _trial_file(folder, stem):
    """``folder/stem.csv``, else ``folder/stem.csv.gz``."""
    for path in (folder / f"{stem}.csv", folder / f"{stem}.csv.gz"):
        if path.is_file():
            return path
    raise FileNotFoundError(f"trial file {folder / stem}.csv (or .csv.gz) not found")


def read_csv(folder, stem, columns):
    """{column: array} of ``folder/stem.csv`` or ``.csv.gz`` (``_read_csv_file``)."""
    return _read_csv_file(_trial_file(folder, stem), columns)


def _read_csv_file(path, columns):
    """{column: array} of the csv file ``path``, sorted by its first column; rows with a missing value
    are dropped (as their YAMLF:54-78). Every value must be a finite number within ``LIMITS``; an
    error names the file, the line and the column."""
    text = _read_text(path)
    table = _fast_table(text, columns)
    if table is not None and table.shape[0] >= 2:
        out = {c: table[:, j] for j, c in enumerate(columns)}
        return _checked(path, out, np.arange(2, table.shape[0] + 2))
    header, rows = _read_rows(path, text)
    missing = [c for c in columns if header and c not in header]
    if not rows or missing:
        why = f"columns {missing} missing (has {list(header)})" if rows else "no rows"
        raise ValueError(f"{path}: {why}")
    keep = [(line, r) for line, r in enumerate(rows, start=2) if all(r[c] not in ("", None) for c in columns)]
    if len(keep) < 2:
        raise ValueError(f"{path}: needs >= 2 complete rows (every one of {columns}), got {len(keep)}")
    out = {}
    for c in columns:
        try:
            out[c] = np.array([float(r[c]) for _, r in keep])
        except ValueError:
            line, r = next((line, r) for line, r in keep if not _is_number(r[c]))
            raise ValueError(f"{path}: line {line}, column {c!r}: {r[c]!r} is not a number") from None
    return _checked(path, out, np.array([line for line, _ in keep]))


def _checked(path, out, lines):
    """``out`` sorted by its first column, once every value is a finite number within ``LIMITS`` and
    every quaternion a unit one; else a ValueError naming the file, the line (``lines``: the line of
    each row) and the column."""
    for c, v in out.items():
        bound = _limit(c)
        bad = ~np.isfinite(v) if bound is None else ~(np.abs(v) <= bound)
        if np.any(bad):
            i = int(np.argmax(bad))
            within = "" if bound is None else f" within +-{bound:g}"
            raise ValueError(f"{path}: line {lines[i]}, column {c!r}: {float(v[i])!r} is not a finite "
                             f"number{within}")
    quat = [c for c in ("w_ori", "x_ori", "y_ori", "z_ori") if c in out]
    if quat:
        with np.errstate(over="ignore"):     # a 1e300 component: an infinite norm, refused below
            norm = np.linalg.norm(np.column_stack([out[c] for c in quat]), axis=1)
        bad = ~(np.abs(norm - 1.0) <= QUAT_NORM_TOL)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"{path}: line {lines[i]}: the quaternion {quat} has norm {norm[i]:.6g}, not 1 "
                             f"(+-{QUAT_NORM_TOL:g})")
    order = np.argsort(out[next(iter(out))], kind="stable")
    return {c: v[order] for c, v in out.items()}


def _is_number(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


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


def trial_manifest():
    """{trial ID: row} of the shipped trials' manifest (``trials/manifest.csv``, written by the data's
    ``convert.py`` from the dataset description): ``planned`` (the planned trajectory, ``traj<NNN>`` or
    ``alt<NNN>``: split train/validation by it), ``segment`` (int, the ``-k``), ``planned_set``,
    ``planned_duration_s`` and ``start_time_s`` (float), ``quality`` (``exclude``, ``oddity``,
    ``very_good``, ``medium_good`` or ``ok``: the authors' notes), ``mocap`` (``ok``, ``faulty`` or
    ``dropout``) and ``notes``."""
    with open(DATA / "manifest.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["segment"] = int(r["segment"])
        r["planned_duration_s"], r["start_time_s"] = float(r["planned_duration_s"]), float(r["start_time_s"])
    return {r["trial"]: r for r in rows}


def _start_time(folder, tid):
    path = folder / f"metadata_{tid}.yml"
    if not path.is_file():
        return float("nan")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text ({e})") from None
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "start_time":
            try:
                t = float(value)
            except ValueError:
                t = float("nan")
            if not math.isfinite(t) or abs(t) > LIMITS["time_secs"]:
                raise ValueError(f"{path}: start_time {value.strip()!r} is not a number of seconds within "
                                 f"+-{LIMITS['time_secs']:g}")
            return t
    raise ValueError(f"{path}: no start_time")


def load_trial(spec) -> Trial:
    """The measurements of trial ``spec`` (``trial_location``), every file read and checked
    (``_read_csv_file``): a file that is missing, damaged or holds a value that is not a plausible number
    is refused with an error naming it."""
    folder, tid = trial_location(spec)
    paths = [_trial_file(folder, f"traj{tid}_{s}") for s in ("imu", "joint_states", "mocap")]
    imu = _read_csv_file(paths[0], ["time_secs", "w_ori", "x_ori", "y_ori", "z_ori", "x_angvel", "y_angvel",
                                    "z_angvel"])
    js = _read_csv_file(paths[1], ["time_secs"] + [f"axis_{a}_pos" for a in JOINT_AXES])
    mc = _read_csv_file(paths[2], ["time_secs", "x_pose", "y_pose", "z_pose", "w_ori", "x_ori", "y_ori",
                                   "z_ori"])
    if not imu["time_secs"][-1] > 0:
        raise ValueError(f"{paths[0]}: the IMU record ends at t = {imu['time_secs'][-1]:g} s: the comparison "
                         f"window [0, last IMU time) is empty")
    quat = lambda d: continuous(np.column_stack([d[k] for k in ("w_ori", "x_ori", "y_ori", "z_ori")]))  # noqa: E731
    q = np.column_stack([js[f"axis_{a}_pos"] for a in JOINT_AXES]) - JOINT_OFFSETS
    return Trial(tid, folder, imu["time_secs"], quat(imu),
                 np.column_stack([imu[k] for k in ("x_angvel", "y_angvel", "z_angvel")]),
                 js["time_secs"], q, mc["time_secs"],
                 np.column_stack([mc[k] for k in ("x_pose", "y_pose", "z_pose")]), quat(mc),
                 _start_time(folder, tid))


def load_trials(specs):
    """``load_trial`` of each spec (``"all"``: every shipped trial), all read (and refused) before
    anything runs; their IDs must not repeat (each names a case of the results)."""
    specs = [specs] if isinstance(specs, (str, Path)) else list(specs)
    specs = [x for s in specs for x in (shipped_trials() if str(s) == "all" else [s])]
    if not specs:
        raise ValueError("pool-replay: no trial given")
    trials = [s if isinstance(s, Trial) else load_trial(s) for s in specs]
    ids = [t.id for t in trials]
    if len(set(ids)) != len(ids):
        raise ValueError(f"pool-replay: trial IDs repeat: {ids}")
    return trials


def continuous(quat):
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
def model_source(mjcf):
    """What ``Plant`` takes for ``mjcf``: None is the shipped ``bluerov2-alpha5.xml``; a bare name that
    is not a file here but a shipped model's (``urvm_mj.resources.shipped_mjcf``) is that model."""
    if mjcf is None:
        return shipped_mjcf()
    bare = isinstance(mjcf, str) and not any(c in mjcf for c in ("<", "/", os.sep))
    if bare and not Path(mjcf).is_file() and mjcf in shipped_mjcf_names():
        return mjcf_path(mjcf)
    return mjcf


def joint_inertia(mjcf, q):
    """Diagonal of the arm's joint-space mass matrix (added mass included) on a welded vehicle at q:
    the servo's design inertia."""
    return _design_inertia(Model(URVM.from_mjcf(mjcf), fixed_base=True), q)


def _design_inertia(welded, q):
    H = crba(welded, Data(welded), State(q=np.asarray(q, float), qd=np.zeros(len(q))))
    return np.diag(H).copy()


@dataclass(frozen=True)
class _Setup:
    """What one model gives every trial replayed on it: the plant (compiled once), its welded
    articulated-body model (the servo's design inertia) and the vehicle CoM."""
    plant: Plant
    welded: Model
    com: np.ndarray


def _setup(mjcf, integrator, timestep, backend):
    src = model_source(mjcf)
    plant = Plant(src, thrusters=False, integrator=integrator, timestep=timestep, backend=backend)
    if plant.n_joints != 4 or not plant.floating:
        raise ValueError(f"pool-replay needs the free-floating 4-joint BlueROV2 + Alpha 5 model, got "
                         f"{plant.n_joints} joints (floating: {plant.floating})")
    desc = URVM.from_mjcf(src)
    return _Setup(plant, Model(desc, fixed_base=True), desc.vehicle.com)


def check_model(mjcf):
    """Build the plant of ``mjcf`` (``model_source``) as the replay does, refusing what it would
    refuse (ValueError / FileNotFoundError naming the file), before anything is simulated."""
    _setup(mjcf, "rk4", 0.001, None)


@dataclass(frozen=True)
class _Inputs:
    """One trial's replay inputs, as both loops use them."""
    eta0: np.ndarray
    nu0: np.ndarray
    q0: np.ndarray
    qd0: np.ndarray
    servo: JointServo
    t_grid: np.ndarray
    every: int
    q_ref: np.ndarray        # (n_steps + 1) x 4: the measured angle at every step index
    qd_ref: np.ndarray


def _inputs(trial, setup, servo_hz, duration):
    eta0, nu0, q0, qd0 = initial_state(trial)
    dt = setup.plant.timestep
    servo = JointServo.tuned(_design_inertia(setup.welded, q0), servo_hz, TORQUE_LIMITS, dt=dt)
    t_grid = grid(trial)
    if duration is not None:
        t_grid = t_grid[t_grid <= duration + 1e-9]
    every = int(round(GRID / dt))
    if abs(every * dt - GRID) > 1e-12:
        raise ValueError(f"timestep {dt:g} s must divide the {GRID} s comparison grid")
    n_steps = (len(t_grid) - 1) * every
    t_steps = np.arange(n_steps + 1) * dt
    return _Inputs(eta0, nu0, q0, qd0, servo, t_grid, every, interp_rows(trial.joint_t, trial.q, t_steps),
                   reference_rate(trial, t_steps))


def _checked_options(duration, linear_drag):
    lin = None if linear_drag is None else vector(linear_drag, 6, "linear_drag (N s/m, N m s)", nonneg=True)
    if duration is not None:
        duration = scalar(duration, "duration (s)", positive=True)
        if duration < GRID:
            raise ValueError(f"duration (s) = {duration!r} is shorter than one step of the {GRID} s "
                             f"comparison grid: nothing would be compared")
    return duration, lin


def _compiled(backend):
    """Whether the compiled replay runs: backend "python" never, "native" always (NativeUnavailable
    when it is not built), None when the native library loads."""
    if backend not in (None, "native", "python"):
        raise ValueError(f"backend must be None, 'native' or 'python', got {backend!r}")
    if backend == "python":
        return False
    if backend == "native":
        replay_compiled.library()
        return True
    return replay_compiled.available()


def replay(spec, *, mjcf=None, backend=None, servo_hz=SERVO_HZ, duration=None, integrator="rk4",
           timestep=0.001, linear_drag=None, progress=False):
    """Replay one trial; returns (simulated case, measured case, metrics).

    ``linear_drag``: 6 coefficients [X_u Y_v Z_w K_p M_q N_r] (N s/m, N m s) of a linear vehicle drag
    -D nu at the vehicle origin, applied as an external wrench held over each step (our drag law is
    quadratic only, so the MJCF cannot carry Wu's linear terms, WU_LINEAR_DRAG); None: none (the model
    as the file describes it).

    ``backend``: None (the compiled replay, urvm_mj/native/src/urvm_replay.c, when the native library
    has it, else the Python loop, ``replay_python``, on the default plant), "native" (compiled) or
    "python" (the Python loop on the Python-backend plant). The compiled replay gives the
    Python loop's numbers on the same (native) plant bit for bit
    (tests/experiments/test_pool_replay.py::test_compiled_replay_equals_the_python_loop).
    ``progress``: the Python loop's progress lines (the compiled replay prints none)."""
    trial = load_trial(spec) if not isinstance(spec, Trial) else spec
    if _compiled(backend):
        return replay_many([trial], mjcf=mjcf, threads=1, duration=duration, servo_hz=servo_hz,
                           integrator=integrator, timestep=timestep, linear_drag=linear_drag,
                           backend="native")[0]
    return replay_python(trial, mjcf=mjcf, backend=backend, servo_hz=servo_hz, duration=duration,
                         integrator=integrator, timestep=timestep, linear_drag=linear_drag, progress=progress)


def replay_python(spec, *, mjcf=None, backend=None, servo_hz=SERVO_HZ, duration=None, integrator="rk4",
                  timestep=0.001, linear_drag=None, progress=False):
    """``replay`` with the servo and the plant stepped from Python, on the plant of ``backend``
    (``Plant``'s: None, "native", "python"): the readable reference of the compiled replay."""
    trial = load_trial(spec) if not isinstance(spec, Trial) else spec
    duration, lin = _checked_options(duration, linear_drag)
    setup = _setup(mjcf, integrator, timestep, backend)
    plant, com = setup.plant, setup.com
    inp = _inputs(trial, setup, servo_hz, duration)
    plant.set_state(t=0.0, eta=inp.eta0, nu=inp.nu0, q=inp.q0, qd=inp.qd0)
    servo, every, dt = inp.servo, inp.every, plant.timestep
    n_steps = len(inp.q_ref) - 1
    rows = {k: [] for k in ("t", "eta", "nu", "q", "qd", "qpos", "tau")}
    tau = np.zeros(4)
    for k in range(n_steps + 1):
        s = plant.state
        tau = servo.torque(s.q, s.qd, inp.q_ref[k], inp.qd_ref[k])
        if k % every == 0:
            for key, v in (("t", s.t), ("eta", s.eta), ("nu", s.nu), ("q", s.q), ("qd", s.qd),
                           ("qpos", plant.data.qpos.copy()), ("tau", tau)):
                rows[key].append(np.array(v, copy=True))
        if k < n_steps:
            try:
                plant.step(tau=tau, wrench=None if lin is None else _at_com(-lin * s.nu, com))
            except SimulationDiverged as e:
                raise SimulationDiverged(e.t, e.last_state, f"trial {trial.id}: {e.why}") from None
        if progress and k % 5000 == 0:
            print(f"  {trial.id}: t = {k * dt:6.2f} / {n_steps * dt:.2f} s", file=sys.stderr, flush=True)
    return _results(trial, {k: np.array(v) for k, v in rows.items()}, inp.t_grid)


def _results(trial, sim, t_grid):
    """(sim, ghost, metrics) from the recorded rows ``sim`` (t, eta, nu, q, qd, qpos, tau)."""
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


def replay_many(specs, *, mjcf=None, threads=None, duration=None, servo_hz=SERVO_HZ, integrator="rk4",
                timestep=0.001, linear_drag=None, backend=None):
    """Replay several trials on one model; a list of ``(sim, ghost, metrics)``, one per spec in the
    order given, each exactly what ``replay(spec, mjcf=mjcf, ...)`` returns for it.

    ``specs``: trial IDs (shipped), ``DIR/ID`` strings or paths, or ``Trial`` objects (``load_trial``);
    every one is read and checked before anything runs. Pass ``Trial`` objects when calling this many
    times: the files are then read once. A variant of a trial (e.g. its joint reference shifted in
    time) is ``dataclasses.replace(trial, joint_t=trial.joint_t + offset)``.
    ``mjcf``: the model, as ``Plant`` takes it (a path, a shipped name such as ``bluerov2-alpha5.xml``,
    an XML string or a ``mujoco.MjSpec``, which is copied, not changed); None: the shipped
    ``bluerov2-alpha5.xml``. It is compiled ONCE per call and serves every trial (each trial starts
    from its own initial state, set into one scratch MjData per thread), and its description
    (``URVM.from_mjcf``: the servo's design inertia, the vehicle CoM) is read once too.
    ``threads``: None (default): min(len(specs), os.cpu_count()); an int >= 1. The trials run on the
    compiled loop's thread pool (urvm_mj/native/src/urvm_replay.c); the results are bit-identical
    whatever the thread count (each trial's arithmetic is its own).
    ``duration``, ``servo_hz``, ``integrator``, ``timestep``, ``linear_drag``: as ``replay``.
    ``backend``: None (compiled when the native library has it, else ``replay_python`` per trial on
    the default plant), "native" (the compiled replay; NativeUnavailable when it is not built) or
    "python" (``replay_python`` per trial on the Python-backend plant); the Python loop ignores
    ``threads``.

    Errors: a bad option or trial file raises ValueError / FileNotFoundError naming it before any
    trial runs; a trial whose simulation diverges raises ``urvm_mj.plant.SimulationDiverged`` naming
    the trial after the others ran (no partial list is returned).
    """
    if isinstance(specs, (str, Path, Trial)):
        specs = [specs]
    trials = [s if isinstance(s, Trial) else load_trial(s) for s in specs]
    if not trials:
        raise ValueError("replay_many: no trial given")
    if threads is None:
        threads = os.cpu_count() or 1
    elif isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"replay_many: threads must be a whole number >= 1 or None, got {threads!r}")
    duration, lin = _checked_options(duration, linear_drag)
    if not _compiled(backend):
        return [replay_python(t, mjcf=mjcf, backend=backend, servo_hz=servo_hz, duration=duration,
                              integrator=integrator, timestep=timestep, linear_drag=linear_drag)
                for t in trials]
    setup = _setup(mjcf, integrator, timestep, "native")
    plant = setup.plant
    m, d = plant.model, plant.data
    fresh = np.empty(mujoco.mj_stateSize(m, replay_compiled.STATE))
    mujoco.mj_getState(m, d, fresh, replay_compiled.STATE)
    jobs, grids = [], []
    for trial in trials:
        inp = _inputs(trial, setup, servo_hz, duration)
        # the state a fresh Plant has after set_state (what the Python loop starts from)
        mujoco.mj_setState(m, d, fresh, replay_compiled.STATE)
        plant.set_state(t=0.0, eta=inp.eta0, nu=inp.nu0, q=inp.q0, qd=inp.qd0)
        start = np.empty_like(fresh)
        mujoco.mj_getState(m, d, start, replay_compiled.STATE)
        sv = inp.servo
        jobs.append(replay_compiled.ReplayJob(
            m, start, plant.qpos_adr, plant.dof_adr, kp=sv.kp, kd=sv.kd, ki=sv.ki, tau_max=sv.tau_max,
            dt=sv.dt, q_ref=inp.q_ref, qd_ref=inp.qd_ref, every=inp.every, lin=lin, com=setup.com))
        grids.append(inp.t_grid)
    replay_compiled.run(m, jobs, threads)
    for trial, job in zip(trials, jobs):
        if job.why != replay_compiled.WHY_OK:
            mujoco.mj_setState(m, d, job.state, replay_compiled.STATE)
            mujoco.mj_forward(m, d)
            raise SimulationDiverged(float(d.time) + plant.timestep, plant.state,
                                     f"trial {trial.id}: {replay_compiled.WHY_TEXT[job.why]}")
    out = []
    for trial, job, t_grid in zip(trials, jobs, grids):
        t, qpos, qvel, tau = job.records()
        eta, nu = free_joint_to_fossen(qpos[:, :7], qvel[:, :6])    # Plant.state's bits, batched
        sim = {"t": t, "eta": eta, "nu": nu, "q": qpos[:, plant.qpos_adr], "qd": qvel[:, plant.dof_adr],
               "qpos": qpos, "tau": tau}
        out.append(_results(trial, sim, t_grid))
    return out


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
             timestep=0.001, linear_drag=None, progress=True, threads=None):
    """The pool-replay experiment over one or several trials (default: the 12 shipped ``_alt_``
    trials) on ``mjcf`` (``model_source``: a path, a shipped name, an XML string, an MjSpec; default
    the shipped ``bluerov2-alpha5.xml``). Cases: ``<ID>`` (simulated, with the measured series on the
    same time base) and ``measured_<ID>`` (the measured vehicle, drawn as a ghost in the recording).
    ``backend`` as ``replay``; the compiled replay runs the trials together on ``threads``
    (``replay_many``); the Python loop one after the other on the ``backend`` plant."""
    trials = load_trials(ALT_TRIALS if trial is None else trial)
    ids = [t.id for t in trials]
    cases, per = {}, {}
    compiled = _compiled(backend)
    if progress:
        how = "compiled, all at once" if compiled else "Python loop"
        print(f"  replaying {len(trials)} trial(s), {sum(t.t_end for t in trials):.1f} s of data ({how})",
              file=sys.stderr, flush=True)
    if compiled:
        results = replay_many(trials, mjcf=mjcf, threads=threads, duration=duration, servo_hz=servo_hz,
                              integrator=integrator, timestep=timestep, linear_drag=linear_drag,
                              backend="native")
    else:
        results = [replay_python(tr, mjcf=mjcf, backend=backend, servo_hz=servo_hz, duration=duration,
                                 integrator=integrator, timestep=timestep, linear_drag=linear_drag,
                                 progress=progress) for tr in trials]
    for tr, (sim, ghost, m) in zip(trials, results):
        cases[f"measured_{tr.id}"] = ghost
        cases[tr.id] = sim
        per[tr.id] = m
    model = Plant(model_source(mjcf), thrusters=False, backend="python").model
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
