"""What a fit writes: the identified MJCF's header, ``fit.json`` and the figures (docs/identify.md,
"Outputs")."""
import math

import numpy as np


def _fmt(p, v, s):
    if p.unit == "rad":
        return f"{math.degrees(v):+.4f} +- {math.degrees(s):.4f} deg"
    return f"{v:.6g} +- {s:.2g} {p.unit}".rstrip()


def header(fit):
    """The comment put at the top of identified.xml: what was fitted, from which data, with sigma."""
    lines = [f"  Identified by urvm-mj identify from {fit.mjcf}",
             f"  training trials: {', '.join(fit.train)}",
             f"  resting recordings: {', '.join(fit.resting) or 'none'}; residual channels: "
             f"{', '.join(fit.channels)}",
             "  fitted (value +- 1 sigma; sigma = the larger of Gauss-Newton and trial bootstrap, fit.json):"]
    for p, v, s in zip(fit.params, fit.values, fit.sigma):
        if p.name in fit.fitted:
            lines.append(f"    {p.name} = {_fmt(p, v, s)} (prior {_fmt(p, p.mean, p.sigma)})")
    for n, why in fit.flagged.items():
        lines.append(f"    {n}: held at its prior, {why}")
    sensor = [p for p in fit.params if p.kind in ("imu", "time_offset") and p.name in fit.fitted]
    if sensor:
        lines.append("  Not in this file (sensor, not vehicle): " + ", ".join(p.name for p in sensor)
                     + "; apply them to the measurement (urvm_mj.identify.residuals.corrected_trial)")
    return "\n".join(lines).replace("--", "- -")


def as_json(fit):
    """The fit as fit.json holds it (plain floats, degrees where said)."""
    return {
        "mjcf": fit.mjcf,
        "train": fit.train, "validate": fit.validate, "resting": fit.resting, "channels": list(fit.channels),
        "parameters": [
            {"name": p.name, "unit": p.unit, "value": float(v), "sigma": float(s),
             "sigma_gauss_newton": float(g),
             "sigma_bootstrap": None if not np.isfinite(b) else float(b), "prior_mean": p.mean,
             "prior_sigma": p.sigma, "lower": p.lower, "upper": p.upper, "nominal": p.nominal,
             "fitted": p.name in fit.fitted, "posterior_over_prior_sigma": float(g / p.sigma)}
            for p, v, s, g, b in zip(fit.params, fit.values, fit.sigma, fit.sigma_gn, fit.sigma_bootstrap)],
        "correlation": {"names": [p.name for p in fit.params],
                        "matrix": np.round(fit.correlation, 6).tolist()},
        "flagged": fit.flagged,
        "noise": {"sensor": fit.noise, "kappa": fit.kappa, "tau_samples": fit.tau,
                  "chi2_per_sample": fit.chi2},
        "per_trial": fit.per_trial,
        "summary": fit.summary(),
        "resting_attitude": fit.rest_metrics,
        "solver": fit.solver,
        "rounds": fit.history,
        "wall_s": fit.wall_s,
    }


def figures(fit, folder):
    """residuals.png (per-trial pitch and roll RMSE before/after) and uncertainty.png (posterior over
    prior sigma). Needs matplotlib (the plot extra); returns the file names written, [] without it."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    ids = list(fit.per_trial)
    x = np.arange(len(ids))
    fig, ax = plt.subplots(2, 1, figsize=(max(6, 0.45 * len(ids) + 2), 6), sharex=True)
    for a, k, lab in zip(ax, ("pitch_rmse_deg", "roll_rmse_deg"), ("pitch RMSE (deg)", "roll RMSE (deg)")):
        a.bar(x - 0.2, [fit.per_trial[i]["before"][k] for i in ids], 0.4, label="before (file)")
        a.bar(x + 0.2, [fit.per_trial[i]["after"][k] for i in ids], 0.4, label="after (fit)")
        a.set_ylabel(lab)
        a.legend(fontsize=8)
    ax[1].set_xticks(x)
    ax[1].set_xticklabels([f"{i}{' (v)' if fit.per_trial[i]['set'] == 'validate' else ''}" for i in ids],
                          rotation=60, ha="right", fontsize=7)
    ax[0].set_title("against the IMU; (v) = validation trial, not used in the fit", fontsize=9)
    fig.tight_layout()
    fig.savefig(folder / "residuals.png", dpi=100)
    plt.close(fig)
    fig, a = plt.subplots(figsize=(7, 0.35 * len(fit.params) + 1.5))
    r = fit.sigma_gn / np.array([p.sigma for p in fit.params])
    colors = ["C0" if p.name in fit.fitted else "0.6" for p in fit.params]
    a.barh(np.arange(len(r)), r, color=colors)
    a.axvline(0.5, color="C3", lw=0.8, ls="--")
    a.set_yticks(np.arange(len(r)))
    a.set_yticklabels([p.name for p in fit.params], fontsize=8)
    a.set_xscale("log")
    a.set_xlabel("posterior sigma / prior sigma (grey: held at the prior)")
    fig.tight_layout()
    fig.savefig(folder / "uncertainty.png", dpi=100)
    plt.close(fig)
    return ["residuals.png", "uncertainty.png"]
