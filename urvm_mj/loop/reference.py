"""The Python closed loop: the readable reference of ``urvm_loop.c`` and the path for what the
compiled loop cannot take (a Python-backend plant or keeper, a pilot that must run per step).

Per step, in this order: t = plant.time; tau = pilot(t); volts = keeper(Measurement.from_plant(...));
record every ``record_every`` steps and the last (``forward`` with this step's inputs, then
``records.record``); step with (tau, volts) unless it was the last."""
import numpy as np

from ..checks import count
from ..control import Measurement, pose_errors_body
from ..records import record, stack, state_record
from ..scenarios import profile


def sensed(sensors, m):
    """The Measurement the controller sees: ``sensors.apply`` on [eta, nu, q, qd, omega]."""
    n, h = m.q.size, m.omega.size
    truth = np.concatenate((m.eta, m.nu, m.q, m.qd, m.omega))
    y = np.asarray(sensors.apply(m.t, truth), dtype=float)
    return Measurement(t=m.t, eta=y[:6], nu=y[6:12], q=y[12:12 + n], qd=y[12 + n:12 + 2 * n], tau=m.tau,
                       omega=y[12 + 2 * n:12 + 2 * n + h], current=m.current)


def reference_loop(plant, n, tau, *, keeper=None, current_known=True, record_every=10, series="full",
                   progress=None, sensors=None, drive=None):
    """``n`` steps of ``plant`` (see ``closed_loop``); the series of ``closed_loop``. ``n`` and
    ``record_every`` are whole numbers (>= 0 and >= 1), refused in ``closed_loop``'s words."""
    n = count(n, "n")
    record_every = count(record_every, "record_every", minimum=1)
    tau = profile(np.zeros(plant.n_joints) if tau is None else tau)
    eta0 = plant.state.eta.copy()
    Lam = plant.thruster_map() if plant.n_thrusters else None
    known = plant.current if current_known else None
    rows, volts = [], None
    tv_step = np.zeros(6)
    last_w = None
    L = {}
    for k in range(n + 1):
        t = plant.time
        tau_k = tau(t)
        extra = {}
        if keeper is not None:
            m = Measurement.from_plant(plant, tau=tau_k, current=known)
            if sensors is not None and keeper.due(m.t):
                m = sensed(sensors, m)
            volts = keeper(m)
            L = keeper.last
            w = L["wrench_cmd"]
            if last_w is not None:
                tv_step += np.abs(w - last_w)
            last_w = w
        elif drive is not None and k % drive.hold == 0:
            volts = drive(Measurement.from_plant(plant))
            L = drive.last()
        if series and (k % record_every == 0 or k == n):
            if keeper is not None:
                extra = {"s": L["s"], "boundary_layer": L["boundary_layer"], "wrench_cmd": L["wrench_cmd"],
                         "thrust_cmd": L["thrust_cmd"], "ua_est": L["ua_est"], "f_hat": L["f_hat"]}
            elif drive is not None:
                extra = dict(L)
            if series == "full":
                plant.forward(tau_k, volts)
                if keeper is not None:
                    extra["wrench_delivered"] = Lam @ plant.thrust()
                extra["error_body"] = pose_errors_body(plant.state.eta, eta0)
                rows.append(record(plant, extra))
            else:
                plant.forward(tau_k, volts)   # only to set the inputs the row reports
                extra["error_body"] = pose_errors_body(plant.state.eta, eta0)
                rows.append(state_record(plant, extra))
        if k < n:
            plant.step(tau=tau_k, voltage=volts)
            if progress is not None:
                progress.update(k + 1)
    if progress is not None:
        progress.close()
    if not series:
        plant.forward(tau_k, volts)
        return {}
    c = stack(rows)
    if keeper is not None:
        c["tv_step"] = tv_step
        c["tv_sampled"] = np.sum(np.abs(np.diff(c["wrench_cmd"], axis=0)), axis=0)
    return c
