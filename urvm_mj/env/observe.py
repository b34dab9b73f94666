"""The station-keeping observation and reward through their compiled twin (native/src/urvm_env.c).

``StationObserver(plant, params)`` computes, from the plant's MjData, the row [position 3,
orientation 4, euler 3, body_velocity 6, joint_positions n, joint_velocities n, propeller_rates h,
pose_error 6, pilot_torque n, reward] of ``StationKeeping`` (``layout``); the batched env gets the same
rows from inside its compiled batch (``urvm_mj.loop.compiled_loop.Batch``), one per copy, on the copies'
threads. The formulas of ``urvm_mj.env.tasks`` are the reference and the path without the native
library; the C differs from them only where libm's transcendental functions differ from numpy's in
the last bit (tests/env/test_observe.py). Every env of a built install observes through here, so the
single env, the batched env and the Python loop give the same bits.
"""
import collections
import ctypes

import numpy as np

from ..native import NativeUnavailable, bind, layouts

ABI = 1
REF = 10                 # eta0 (6), quat0 (4)
_P, _I = ctypes.c_void_p, ctypes.c_int


def station_obs():
    """The ctypes class of ``StationObs`` (urvm_env.h), built from its layout table
    (urvm_mj.native.layouts)."""
    return layouts.structure("station_obs")


def library():
    obs_t = station_obs()
    return bind("env", "station-keeping observation",
                {"urvm_env_obs_abi": ABI, "urvm_env_obs_struct_size": ctypes.sizeof(obs_t)},
                {"observe": (_I, (ctypes.POINTER(obs_t), _P))})


def layout(n, h):
    """((key, slice), ...) of the observation row of a plant with n joints and h thrusters (the layout
    table "obs_row" of urvm_env.c) and the row's width; the reward is the row's last entry."""
    keys = tuple((key, sl) for key, sl in layouts.slices("obs_row", n, h).items() if key != "reward")
    return keys, layouts.size("obs_row", n, h)


def split(rows, keys):
    """(observations, rewards) of observation rows (one row or (n, width))."""
    obs = collections.OrderedDict((key, rows[..., sl].copy()) for key, sl in keys)
    return obs, (float(rows[-1]) if rows.ndim == 1 else rows[:, -1].copy())


class StationObserver:
    """The compiled observation of one plant's MjData (its index arrays and pointers made once)."""

    def __init__(self, plant, params):
        self._fn = library().urvm_env_observe
        self.data = d = plant.data
        self.keys, self.width = layout(plant.n_joints, plant.n_thrusters)
        # every buffer the C record points into, kept alive here (MjData's arrays do not move)
        self._keep = [np.ascontiguousarray(a, dtype=np.intc) for a in
                      (plant.qpos_adr, plant.dof_adr, plant.thruster_act_adr)]
        self._ref, self._tau = np.zeros(REF), np.zeros(plant.n_joints)
        self._params = np.array(params, dtype=float)
        self._row = np.zeros(self.width)
        q_adr, v_adr, act_adr = (x.ctypes.data for x in self._keep)
        a = station_obs()(qpos=d.qpos.ctypes.data, qvel=d.qvel.ctypes.data, act=d.act.ctypes.data,
                          free_base=int(plant.floating), q_adr=q_adr, v_adr=v_adr, act_adr=act_adr,
                          n=plant.n_joints, h=plant.n_thrusters, ref=self._ref.ctypes.data,
                          tau=self._tau.ctypes.data, params=self._params.ctypes.data)
        self._args = (ctypes.byref(a), self._row.ctypes.data)
        self._struct = a

    def row(self, ref, tau):
        """The observation row at the data's current state (this observer's buffer, overwritten by
        the next call: ``split`` copies what it hands out); ref = [eta0, quat0] (10), tau = the
        pilot's torques (n)."""
        self._ref[:] = ref
        self._tau[:] = tau
        self._fn(*self._args)
        return self._row


def observer(physics, params):
    """The physics' StationObserver (made once per MjData), or None without the native library."""
    cache = physics.derived
    ob = cache.get("station_observer")
    if ob is None or (ob and ob.data is not physics.plant.data):
        try:
            ob = StationObserver(physics.plant, params)
        except NativeUnavailable:
            ob = False
        cache["station_observer"] = ob
    return ob or None
