"""The studies urvm-mj ships (docs/studies.md).

``coupling`` - when does the ABA feedforward pay? The thesis' comparative study (6.5: the E.4
comparative gains, the estimated model 60 % off, the pilot's torques, a current pulse along world X
and Y, both controllers knowing the current, 20 N thrusters) with the ABA and the Newton-Euler
feedforward on the same scenario, over the arm's share of the system's inertia (``arm_scale``), the
current and its duration, the thrust limit, the inertia choice (E.4 b_hat or the model's own), the
control period and the estimate scale. Its sample 0 is the thesis' own scenario.
``feedforward`` - the same comparison on a 5 x 5 grid of arm scale x current (the thesis' other
settings): the heat map of the ratio.
``robustness`` - station keeping (6.4, thesis gains, ABA) under random steady currents, estimate
errors, sensor noise, a slow velocity sensor and latency: the error distributions and the rate of
lost station.

``arm_scale`` s scales every link's mass, rotational inertia, added mass and displaced fluid mass
by s (a denser and bigger arm with the same buoyancy ratio; drag as the thesis') and the pilot's
torques by s, so the arm moves about as in the thesis while its loads on the vehicle grow s-fold:
the controller's description is the scaled arm's estimate, so both controllers know the arm.
"""
import functools
import math
from dataclasses import replace

import numpy as np

from ..control import SMCGains, dof_index
from ..control.sensors import Sensors
from ..hydro import Pulse, Step
from ..loop import Scenario
from ..model import URVM
from ..scenarios import THESIS_TORQUES, PiecewiseTorque
from .measures import ee_path, saturated_time, trapz
from .spaces import Choice, Grid, LogUniform, Space, Uniform
from .study import Study

DOFS = ("x", "y", "psi")
MODELS = {"aba": "aba", "ne": "newton-euler"}
RAMP = 0.05           # the comparative experiment's C1 ramp of the pulse (s)
RECORD_EVERY = 10     # series sampled every 10 ms

THESIS_POINT = {"arm_scale": 1.0, "current": 1.0, "pulse": 0.2, "thrust_limit": 20.0, "inertia": "gains",
                "period": 0.001, "estimate_scale": 1.6}


@functools.lru_cache(maxsize=16)
def arm(scale):
    """(true description, its MJCF or None for the shipped thesis file) with the arm scaled by ``scale``."""
    base = URVM.thesis()
    if scale == 1.0:
        return base, None
    links = []
    for l in base.links:
        h = l.hydro
        if h is not None:
            h = replace(h, added_mass=h.added_mass * scale, displaced_mass=h.displaced_mass * scale)
        links.append(replace(l, mass=l.mass * scale, inertia=np.asarray(l.inertia) * scale, hydro=h))
    desc = replace(base, links=tuple(links))
    return desc, desc.to_mjcf()


@functools.lru_cache(maxsize=64)
def _estimate(scale, estimate_scale):
    return arm(scale)[0].estimated(scale=estimate_scale, added_mass_coriolis=False, thrusters=False)


def pilot(scale):
    if scale == 1.0:
        return THESIS_TORQUES
    return PiecewiseTorque(breaks=THESIS_TORQUES.breaks,
                           taus=tuple(tuple(scale * v for v in row) for row in THESIS_TORQUES.taus))


def _limit(x):
    return None if x is None or not math.isfinite(x) else float(x)


# -- coupling / feedforward -------------------------------------------------------------------------
def comparative_scenarios(params, seed, duration):
    """{fixed, aba, ne}: the welded-vehicle ideal (still water) and the two controllers."""
    p = {**THESIS_POINT, **params}
    s = float(p["arm_scale"])
    _, mjcf = arm(s)
    tau = pilot(s)
    c = float(p["current"])
    current = Pulse((c, c, 0.0), duration=float(p["pulse"]), ramp=RAMP) if c != 0.0 else None
    common = dict(duration=duration, tau=tau, mjcf=mjcf, record_every=RECORD_EVERY, series="state", seed=seed)
    out = {"fixed": Scenario(case="fixed", **common)}
    desc = _estimate(s, float(p["estimate_scale"]))
    for key, model in MODELS.items():
        out[key] = Scenario(current=current, current_known=True, desc=desc, gains=SMCGains.comparative(),
                            model=model, inertia=p["inertia"], period=float(p["period"]),
                            thrust_limit=_limit(p["thrust_limit"]), **common)
    return out


COMPARATIVE_METRICS = tuple(
    [f"{k}_{m}" for m in MODELS for k in ("ee_error_area", "ee_error_max", "saturated_s")]
    + [f"{k}_{d}_{m}" for m in MODELS for d in DOFS for k in ("error_area", "error_max")]
    + ["ee_error_area_ratio", "ee_error_max_ratio"] + [f"error_area_ratio_{d}" for d in DOFS]
)


def comparative_metrics(params, outcomes):
    """Error areas (m s, rad s) and maxima of the end effector against the ideal path and of the
    vehicle against its initial pose (body frame), per controller; ratios ABA / Newton-Euler (< 1:
    the ABA feedforward pays); seconds with some thruster at its limit."""
    p = {**THESIS_POINT, **params}
    desc = arm(float(p["arm_scale"]))[0]
    ideal = outcomes["fixed"].series
    ee_ideal = ee_path(desc, ideal["eta"], ideal["q"])
    out = {}
    for key in MODELS:
        c = outcomes[key].series
        t = c["t"]
        if t.shape != ideal["t"].shape or not np.array_equal(t, ideal["t"]):
            raise ValueError(f"{key}: sampled at other times than the ideal run")
        err = np.linalg.norm(ee_path(desc, c["eta"], c["q"]) - ee_ideal, axis=1)
        out[f"ee_error_area_{key}"] = trapz(err, t)
        out[f"ee_error_max_{key}"] = float(err.max())
        out[f"saturated_s_{key}"] = saturated_time(c["thrust_cmd"], t, _limit(p["thrust_limit"]))
        for d in DOFS:
            e = np.abs(c["error_body"][:, dof_index(d)])
            out[f"error_area_{d}_{key}"] = trapz(e, t)
            out[f"error_max_{d}_{key}"] = float(e.max())
    out["ee_error_area_ratio"] = _ratio(out["ee_error_area_aba"], out["ee_error_area_ne"])
    out["ee_error_max_ratio"] = _ratio(out["ee_error_max_aba"], out["ee_error_max_ne"])
    for d in DOFS:
        out[f"error_area_ratio_{d}"] = _ratio(out[f"error_area_{d}_aba"], out[f"error_area_{d}_ne"])
    return out


def _ratio(a, b):
    return a / b if b > 0 else math.nan


def _ok(cols):
    return [i for i, s in enumerate(cols["status"]) if s == "ok"]


def comparative_summary(cols):
    """Where the ABA feedforward pays: the share of samples with an end-effector error area ratio
    ABA / N-E below 1 (and below 0.9, the thesis' ~10 %), the median ratio overall and per arm scale,
    and the thesis point's own numbers."""
    ok = _ok(cols)
    r = np.array([cols["ee_error_area_ratio"][i] for i in ok], dtype=float)
    r = r[np.isfinite(r)]
    out = {"ok_samples": len(ok)}
    if r.size:
        out.update({"ee_ratio_median": float(np.median(r)), "share_aba_better": float(np.mean(r < 1.0)),
                    "share_aba_better_by_10_percent": float(np.mean(r < 0.9)),
                    "ee_ratio_min": float(r.min()), "ee_ratio_max": float(r.max())})
    for key in ("arm_scale", "current", "pulse", "thrust_limit", "inertia", "period", "estimate_scale"):
        if key in cols:
            out[f"by_{key}"] = _by(cols, key)
    for i in ok:
        pt = {k: cols[k][i] for k in THESIS_POINT if k in cols}
        if pt and all(THESIS_POINT[k] == v for k, v in pt.items()):
            out["thesis_point"] = {"id": cols["id"][i], **{m: cols[m][i] for m in COMPARATIVE_METRICS}}
            break
    return out


_BINS = {"current": (0.0, 0.25, 0.5, 0.75, 1.0 + 1e-12), "pulse": (0.1, 0.2, 0.5, 1.0, 2.0 + 1e-12),
         "estimate_scale": (1.0, 1.25, 1.5, 1.75, 2.0 + 1e-12)}


def _by(cols, key):
    """Per value of ``key`` (or bin, for the continuous ones): the samples, the share that ran to the
    end, the median ABA / N-E ee error area ratio and the share where ABA is better."""
    groups = {}
    for i, v in enumerate(cols[key]):
        if key in _BINS and not isinstance(v, str):
            edges = _BINS[key]
            j = max(k for k in range(len(edges) - 1) if v >= edges[k] or k == 0)
            v = f"[{edges[j]:g}, {min(edges[j + 1], edges[-1] - 1e-12):g})"
        groups.setdefault(str(v), []).append(i)
    out = {}
    for v, idx in groups.items():
        r = [cols["ee_error_area_ratio"][i] for i in idx if cols["status"][i] == "ok"]
        r = np.array([x for x in r if x is not None and math.isfinite(x)], dtype=float)
        out[v] = {"samples": len(idx), "ok_share": float(np.mean([cols["status"][i] == "ok" for i in idx])),
                  "ee_ratio_median": float(np.median(r)) if r.size else math.nan,
                  "share_aba_better": float(np.mean(r < 1.0)) if r.size else math.nan}
    return out


def _axis_figure(cols, folder, plt, dims, name, title):
    """The ratio against each dimension: categories (Choice, Grid) with a little jitter and their
    medians, continuous ones as a scatter; 1 (no difference) and 0.9 (the thesis' ~10 %) marked."""
    ok = _ok(cols)
    r = np.array([cols["ee_error_area_ratio"][i] for i in ok], dtype=float)
    ncol = 4
    nrow = -(-len(dims) // ncol)
    fig, ax = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 3.0 * nrow), sharey=True, squeeze=False)
    jitter = (np.arange(len(ok)) * 0.618034 % 1.0 - 0.5) * 0.3      # deterministic spread
    for a, d in zip(ax.flat, dims):
        x = [cols[d.name][i] for i in ok]
        cats = getattr(d, "options", None) or getattr(d, "values", None)
        if cats is not None:
            pos = np.array([list(cats).index(v) for v in x], dtype=float)
            a.scatter(pos + jitter, r, s=6, alpha=0.5)
            med = [np.nanmedian(r[pos == k]) if np.any(pos == k) else np.nan for k in range(len(cats))]
            a.plot(range(len(cats)), med, "k_", ms=18, mew=2, label="median")
            a.set_xticks(range(len(cats)), [f"{c:g}" if isinstance(c, float) else str(c) for c in cats])
        else:
            a.scatter(np.array(x, dtype=float), r, s=6, alpha=0.5)
            if isinstance(d, LogUniform):
                a.set_xscale("log")
        a.axhline(1.0, color="k", lw=0.8)
        a.axhline(0.9, color="k", lw=0.6, ls="--")
        a.set_xlabel(d.name)
    for a in ax.flat[len(dims):]:
        a.axis("off")
    for row in ax:
        row[0].set_ylabel("ee error area ABA / N-E")
    ax.flat[0].set_yscale("log")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(folder / name, dpi=110)
    plt.close(fig)


def coupling_figures(cols, folder, plt):
    _axis_figure(cols, folder, plt, COUPLING_SPACE.dims, "coupling_ratio_by_axis.png",
                 "ABA / Newton-Euler end-effector error area (below 1: the ABA feedforward pays)")


def feedforward_figures(cols, folder, plt):
    ok = _ok(cols)
    xs, ys = sorted(set(cols["current"][i] for i in ok)), sorted(set(cols["arm_scale"][i] for i in ok))
    if not xs or not ys:
        return
    grid = np.full((len(ys), len(xs)), np.nan)
    for i in ok:
        grid[ys.index(cols["arm_scale"][i]), xs.index(cols["current"][i])] = cols["ee_error_area_ratio"][i]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    im = ax.imshow(np.log2(grid), origin="lower", cmap="RdBu_r", vmin=-1.0, vmax=1.0, aspect="auto")
    for (r, c), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(c, r, f"{v:.3f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
    ax.set_xlabel("current per axis (m/s), 0.2 s pulse")
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys]); ax.set_ylabel("arm scale")
    fig.colorbar(im, label="log2(ee error area ABA / N-E), clipped at x2")
    ax.set_title("When does the ABA feedforward pay? (blue: ABA better)")
    fig.tight_layout()
    fig.savefig(folder / "feedforward_ratio_map.png", dpi=110)
    plt.close(fig)


COUPLING_SPACE = Space(
    Choice("arm_scale", (1.0, 2.0, 5.0, 10.0, 20.0)),
    Uniform("current", 0.0, 1.0),                 # m/s along world X and along Y (thesis: 1)
    LogUniform("pulse", 0.1, 2.0),                # s (thesis: 0.2)
    Choice("thrust_limit", (20.0, 50.0, 100.0, math.inf)),
    Choice("inertia", ("gains", "model")),
    Choice("period", (0.001, 0.002, 0.005, 0.01, 0.02)),
    Uniform("estimate_scale", 1.0, 2.0),
    points=[THESIS_POINT],
)

FEEDFORWARD_SPACE = Space(Grid("arm_scale", (1.0, 2.0, 5.0, 10.0, 20.0)),
                          Grid("current", (0.0, 0.25, 0.5, 0.75, 1.0)))


# -- robustness ---------------------------------------------------------------------------------
LOST_POSITION_M, LOST_YAW_RAD = 0.05, 0.05


def robustness_scenarios(params, seed, duration):
    p = params
    speed, heading = float(p["current_speed"]), float(p["current_heading"])
    current = Step((speed * math.cos(heading), speed * math.sin(heading), 0.0), start=0.5, ramp=0.5)
    lat = int(p["latency"])
    sensors = Sensors(3, 4, seed=seed,
                      position={"sigma": p["position_sigma"], "latency": lat},
                      attitude={"sigma": p["attitude_sigma"], "latency": lat},
                      linear_velocity={"sigma": p["velocity_sigma"], "rate": p["velocity_rate"],
                                       "latency": lat},
                      angular_velocity={"sigma": p["rate_sigma"], "latency": lat})
    return {"controlled": Scenario(duration=duration, tau=THESIS_TORQUES, current=current,
                                   current_known=bool(p["current_known"]),
                                   estimate_scale=float(p["estimate_scale"]), sensors=sensors,
                                   record_every=RECORD_EVERY, series="state", seed=seed)}


ROBUSTNESS_METRICS = tuple([f"error_max_{d}" for d in DOFS] + [f"error_rms_{d}" for d in DOFS]
                           + ["position_error_max", "lost"])


def robustness_metrics(params, outcomes):
    """Maxima and RMS of the true vehicle error (body frame, against the initial pose); ``lost``
    1 when the position error exceeds 5 cm or the yaw error 0.05 rad at some time."""
    c = outcomes["controlled"].series
    out = {}
    for d in DOFS:
        e = c["error_body"][:, dof_index(d)]
        out[f"error_max_{d}"] = float(np.max(np.abs(e)))
        out[f"error_rms_{d}"] = float(np.sqrt(np.mean(e ** 2)))
    pos = float(np.max(np.linalg.norm(c["error_body"][:, :2], axis=1)))
    out["position_error_max"] = pos
    out["lost"] = float(pos > LOST_POSITION_M or out["error_max_psi"] > LOST_YAW_RAD)
    return out


def robustness_summary(cols):
    n = len(cols["status"])
    ok = _ok(cols)
    lost = sum(1 for i in range(n) if cols["status"][i] != "ok" or cols["lost"][i] == 1.0)
    out = {"samples": n, "lost_rate": lost / n if n else math.nan,
           "lost_threshold": {"position_m": LOST_POSITION_M, "yaw_rad": LOST_YAW_RAD},
           "failed_runs": n - len(ok)}
    for key in ("latency", "velocity_rate"):
        by = {}
        for i in range(n):
            by.setdefault(cols[key][i], []).append(cols["status"][i] != "ok" or cols["lost"][i] == 1.0)
        out[f"lost_rate_by_{key}"] = {str(k): float(np.mean(v)) for k, v in sorted(by.items())}
    return out


def robustness_figures(cols, folder, plt):
    ok = _ok(cols)
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.4))
    shown = (("position_error_max", "m"), ("error_max_psi", "rad"), ("error_rms_x", "m"))
    for a, (m, unit) in zip(ax, shown):
        v = np.array([cols[m][i] for i in ok], dtype=float)
        a.hist(v[np.isfinite(v)], bins=30)
        a.set_xlabel(f"{m} ({unit})")
    ax[0].axvline(LOST_POSITION_M, color="r", lw=0.8); ax[1].axvline(LOST_YAW_RAD, color="r", lw=0.8)
    fig.suptitle("Station keeping under currents, model error, sensor noise and latency")
    fig.tight_layout()
    fig.savefig(folder / "robustness_errors.png", dpi=110)
    plt.close(fig)
    _scatter_lost(cols, folder, plt)


def _scatter_lost(cols, folder, plt):
    ok = _ok(cols)
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.4), sharey=True)
    y = np.array([cols["position_error_max"][i] for i in ok], dtype=float)
    for a, p in zip(ax, ("current_speed", "position_sigma", "latency")):
        a.scatter([cols[p][i] for i in ok], y, s=8, alpha=0.6)
        a.axhline(LOST_POSITION_M, color="r", lw=0.8)
        a.set_xlabel(p)
        if p == "position_sigma":
            a.set_xscale("log")
    ax[0].set_ylabel("max position error (m)")
    fig.tight_layout()
    fig.savefig(folder / "robustness_by_axis.png", dpi=110)
    plt.close(fig)


ROBUSTNESS_SPACE = Space(
    Uniform("current_speed", 0.0, 0.5),           # m/s, a steady current from t = 0.5 s (0.5 s ramp)
    Uniform("current_heading", 0.0, 2 * math.pi),
    Choice("current_known", (True, False)),
    Uniform("estimate_scale", 0.5, 2.0),
    LogUniform("position_sigma", 1e-4, 2e-2),     # m
    LogUniform("attitude_sigma", 1e-4, 2e-2),     # rad
    LogUniform("velocity_sigma", 1e-4, 2e-2),     # m/s
    Choice("velocity_rate", (5.0, 10.0, 100.0)),  # Hz: a DVL at 5-10 Hz, or a fast estimate
    LogUniform("rate_sigma", 1e-4, 1e-2),         # rad/s
    Choice("latency", (0, 1, 2, 5, 10)),          # control periods (1 ms)
)


STUDIES = {s.name: s for s in (
    Study("coupling", "ABA vs Newton-Euler feedforward over arm scale, current, pulse, thrust limit, inertia "
          "choice, control period and estimate scale (sample 0: the thesis' 6.5)", COUPLING_SPACE,
          comparative_scenarios, comparative_metrics, COMPARATIVE_METRICS, samples=1000,
          summary=comparative_summary, figures=coupling_figures),
    Study("feedforward", "when does the ABA feedforward pay: ABA / N-E error on a grid of arm scale x "
          "current (the thesis' other settings)", FEEDFORWARD_SPACE, comparative_scenarios,
          comparative_metrics, COMPARATIVE_METRICS, summary=comparative_summary, figures=feedforward_figures),
    Study("robustness", "station keeping under random currents, estimate errors, sensor noise, a slow "
          "velocity sensor and latency: error distributions and the rate of lost station", ROBUSTNESS_SPACE,
          robustness_scenarios, robustness_metrics, ROBUSTNESS_METRICS, samples=200,
          summary=robustness_summary, figures=robustness_figures),
)}
