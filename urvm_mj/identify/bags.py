"""ROS 2 bags as trials: a user's rosbag2 recordings (MCAP or sqlite3 storage, as ``ros2 bag record``
writes them) read with ``rosbags`` (pure Python, no ROS install; the identify extra) into the same
``pool_replay.Trial`` the CSV trials give, the topics mapped by a small YAML (docs/identify.md, "Your
own vehicle: ROS 2 bags").

``topics.yaml`` (beside the bag folders; one bag folder = one trial, its ID the folder's name):

    imu: /bluerov2/imu                 # sensor_msgs/msg/Imu: orientation, angular_velocity
    joint_states: /alpha/joint_states  # sensor_msgs/msg/JointState
    pose: /mocap/bluerov2/pose         # geometry_msgs/msg/PoseStamped | PoseWithCovarianceStamped |
                                       # nav_msgs/msg/Odometry (optional: without it the position is 0)
    joints: [axis_e, axis_d, axis_c, axis_b]   # JointState names in the model's joint order
    joint_offsets: [3.07, 0.0, 0.0, 2.879]     # q = position - offset (default 0)
    frame: z_up                        # z_up (REP 103: ENU world, FLU body) or z_down (NED, FRD)
    stamp: header                      # header (the messages' header.stamp) or receive (bag time)
    t0: 1700000000.0                   # the trials' t = 0, s on that clock (default: the earliest
                                       # message of the mapped topics in each bag)

Times are (stamp_ns - t0_ns) / 1e9 from the integer nanoseconds, so a bag written from the CSV
(``write_bag``) gives the CSV's arrays bit for bit (tests/identify/test_bags.py).
"""
from pathlib import Path

import numpy as np

from ..experiments import pool_replay as pr

TOPICS = "topics.yaml"
_KEYS = {"imu", "joint_states", "pose", "joints", "joint_offsets", "frame", "stamp", "t0"}


def is_bag_folder(folder):
    """Whether ``folder`` is a folder of bags (it holds a topics.yaml)."""
    return (Path(folder) / TOPICS).is_file()


def read_topics(path):
    """The checked topic map of a topics.yaml."""
    import yaml
    path = Path(path)
    try:
        cfg = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not YAML: {e}") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: must map keys {sorted(_KEYS)} to values, got {type(cfg).__name__}")
    unknown = sorted(set(cfg) - _KEYS)
    if unknown:
        raise ValueError(f"{path}: unknown keys {unknown} (known: {sorted(_KEYS)})")
    for k in ("imu", "joint_states", "joints"):
        if k not in cfg:
            raise ValueError(f"{path}: {k!r} is required")
    joints = cfg["joints"]
    if not (isinstance(joints, list) and joints and all(isinstance(j, str) for j in joints)):
        raise ValueError(f"{path}: joints must be a list of JointState names, got {joints!r}")
    offsets = cfg.get("joint_offsets", [0.0] * len(joints))
    try:
        offsets = np.array([float(v) for v in offsets])
    except (TypeError, ValueError):
        raise ValueError(f"{path}: joint_offsets must be numbers, got {offsets!r}") from None
    if offsets.shape != (len(joints),):
        raise ValueError(f"{path}: joint_offsets has {offsets.size} numbers for {len(joints)} joints")
    frame = cfg.get("frame", "z_up")
    if frame not in ("z_up", "z_down"):
        raise ValueError(f"{path}: frame must be z_up or z_down, got {frame!r}")
    stamp = cfg.get("stamp", "header")
    if stamp not in ("header", "receive"):
        raise ValueError(f"{path}: stamp must be header or receive, got {stamp!r}")
    t0 = cfg.get("t0")
    if t0 is not None and not isinstance(t0, (int, float)):
        raise ValueError(f"{path}: t0 must be a number of seconds, got {t0!r}")
    return dict(imu=str(cfg["imu"]), joint_states=str(cfg["joint_states"]),
                pose=None if cfg.get("pose") is None else str(cfg["pose"]), joints=joints,
                joint_offsets=offsets, frame=frame, stamp=stamp, t0=t0)


def bag_paths(folder):
    """{trial id: bag folder} of the rosbag2 folders (a metadata.yaml inside) in ``folder``."""
    return {p.name: p for p in sorted(Path(folder).iterdir())
            if p.is_dir() and (p / "metadata.yaml").is_file()}


def load_folder(folder):
    """{trial id: Trial} of every bag in ``folder`` (all read and checked before anything runs)."""
    folder = Path(folder)
    topics = read_topics(folder / TOPICS)
    paths = bag_paths(folder)
    if not paths:
        raise ValueError(f"{folder}: a topics.yaml but no rosbag2 folder (a folder with a metadata.yaml)")
    return {tid: load_bag(p, topics) for tid, p in paths.items()}


def _stamp_ns(msg, ts, how):
    if how == "receive":
        return int(ts)
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _pose_of(msg):
    pose = msg.pose
    if hasattr(pose, "pose"):           # PoseWithCovarianceStamped, Odometry
        pose = pose.pose
    return pose


def load_bag(path, topics):
    """One bag as a ``pool_replay.Trial`` (z up, FLU, quaternions w x y z, as the CSV trials)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    path = Path(path)
    want = {topics["imu"]: "imu", topics["joint_states"]: "joint_states"}
    if topics["pose"]:
        want[topics["pose"]] = "pose"
    rows = {"imu": [], "joint_states": [], "pose": []}
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as e:   # rosbags raises its own reader errors for a broken bag
        raise ValueError(f"bag {path}: cannot be read ({e})") from None
    try:
        have = {c.topic for c in reader.connections}
        missing = sorted(set(want) - have)
        if missing:
            raise ValueError(f"bag {path}: topics {missing} not in it (has {sorted(have)})")
        conns = [c for c in reader.connections if c.topic in want]
        names = topics["joints"]
        for conn, ts, raw in reader.messages(connections=conns):
            kind = want[conn.topic]
            msg = reader.deserialize(raw, conn.msgtype)
            t = _stamp_ns(msg, ts, topics["stamp"])
            if kind == "imu":
                o, w = msg.orientation, msg.angular_velocity
                rows[kind].append((t, o.w, o.x, o.y, o.z, w.x, w.y, w.z))
            elif kind == "joint_states":
                idx = {n: i for i, n in enumerate(msg.name)}
                absent = [n for n in names if n not in idx]
                if absent:
                    raise ValueError(f"bag {path}: {conn.topic} has no joint {absent} (has {list(msg.name)})")
                rows[kind].append((t, *(float(msg.position[idx[n]]) for n in names)))
            else:
                p = _pose_of(msg)
                o = p.orientation
                rows[kind].append((t, p.position.x, p.position.y, p.position.z, o.w, o.x, o.y, o.z))
    finally:
        reader.close()
    for kind in ("imu", "joint_states") + (("pose",) if topics["pose"] else ()):
        if len(rows[kind]) < 2:
            raise ValueError(f"bag {path}: topic {[k for k, v in want.items() if v == kind][0]} has "
                             f"{len(rows[kind])} messages, needs >= 2")
    stamps = [r[0] for k in rows for r in rows[k]]
    t0 = min(stamps) if topics["t0"] is None else int(round(float(topics["t0"]) * 1e9))
    imu_t, imu = _table(rows["imu"], t0)
    js_t, js = _table(rows["joint_states"], t0)
    quat, gyro = imu[:, :4], imu[:, 4:]
    if topics["pose"]:
        mc_t, mc = _table(rows["pose"], t0)
        pos, mquat = mc[:, :3], mc[:, 3:]
    else:                                   # no motion capture: the IMU's attitude, position 0
        mc_t, pos, mquat = imu_t, np.zeros((len(imu_t), 3)), quat
    if topics["frame"] == "z_down":         # to the dataset's z-up convention: R -> C R C, v -> C v
        flip = np.array([1.0, 1.0, -1.0, -1.0])
        quat, mquat = quat * flip, mquat * flip
        gyro, pos = gyro * [1.0, -1.0, -1.0], pos * [1.0, -1.0, -1.0]
    q = js - topics["joint_offsets"]
    return pr.Trial(path.name, path, imu_t, pr.continuous(quat), gyro, js_t, q, mc_t, pos,
                    pr.continuous(mquat), float("nan"))


def _table(rows, t0):
    """(t, values) sorted by time (stable, as the CSV reader), rows with a non-finite value dropped."""
    a = np.array([r[1:] for r in rows], float)
    t = (np.array([r[0] for r in rows], dtype=np.int64) - t0) / 1e9
    keep = np.all(np.isfinite(a), axis=1)
    a, t = a[keep], t[keep]
    order = np.argsort(t, kind="stable")
    return t[order], a[order]


def write_bag(path, *, imu, joint_states, pose=None, joints, t0_ns=0, storage="mcap", topics=None):
    """Write a rosbag2 (``storage`` "mcap" or "sqlite3") from arrays, z up as the dataset:
    ``imu = (t, quat_wxyz, gyro)``, ``joint_states = (t, positions)`` (columns named ``joints``),
    ``pose = (t, position, quat_wxyz)``; stamps = t0_ns + round(t * 1e9) ns, in header and bag time.
    ``topics``: names of the imu, joint_states and pose topics (default /imu, /joint_states, /pose).
    What the tests write the shipped CSV trials with; also a way to turn one's CSV logs into bags."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    topics = {"imu": "/imu", "joint_states": "/joint_states", "pose": "/pose", **(topics or {})}
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]

    def header(ns):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                                              nanosec=ns % 1_000_000_000),
                                        frame_id="")

    def quat(q):
        return T["geometry_msgs/msg/Quaternion"](x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0]))

    def vec(v, kind="Vector3"):
        return T[f"geometry_msgs/msg/{kind}"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    msgs = []
    t, qs, ws = imu
    cov = np.zeros(9)
    for k in range(len(t)):
        ns = t0_ns + int(round(t[k] * 1e9))
        msgs.append((ns, "imu", "sensor_msgs/msg/Imu", T["sensor_msgs/msg/Imu"](
            header=header(ns), orientation=quat(qs[k]), orientation_covariance=cov,
            angular_velocity=vec(ws[k]), angular_velocity_covariance=cov, linear_acceleration=vec((0, 0, 0)),
            linear_acceleration_covariance=cov)))
    t, pos = joint_states
    for k in range(len(t)):
        ns = t0_ns + int(round(t[k] * 1e9))
        msgs.append((ns, "joint_states", "sensor_msgs/msg/JointState", T["sensor_msgs/msg/JointState"](
            header=header(ns), name=list(joints), position=np.asarray(pos[k], float),
            velocity=np.zeros(0), effort=np.zeros(0))))
    if pose is not None:
        t, p, qs = pose
        for k in range(len(t)):
            ns = t0_ns + int(round(t[k] * 1e9))
            msgs.append((ns, "pose", "geometry_msgs/msg/PoseStamped", T["geometry_msgs/msg/PoseStamped"](
                header=header(ns), pose=T["geometry_msgs/msg/Pose"](position=vec(p[k], "Point"),
                                                                     orientation=quat(qs[k])))))
    msgs.sort(key=lambda m: m[0])
    with Writer(Path(path), version=9, storage_plugin=plugin) as w:
        conns = {}
        for kind, mtype in (("imu", "sensor_msgs/msg/Imu"), ("joint_states", "sensor_msgs/msg/JointState"),
                            ("pose", "geometry_msgs/msg/PoseStamped")):
            if kind != "pose" or pose is not None:
                conns[kind] = w.add_connection(topics[kind], mtype, typestore=ts)
        for ns, kind, mtype, msg in msgs:
            w.write(conns[kind], ns, ts.serialize_cdr(msg, mtype))
