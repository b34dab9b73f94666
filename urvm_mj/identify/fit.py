"""The fit: bounded nonlinear least squares of the weighted residuals and the prior, its uncertainty and
what the data cannot determine (docs/identify.md, "How", "How sure").

Objective (z = (theta - prior mean) / prior sigma, the solver's variables):

    sum over trials, channels, samples of (r / sigma_noise)^2 / kappa  +  sum over resting recordings of
    (r_rest / REST_SIGMA)^2  +  sum of z^2

``kappa`` = s^2 tau: s^2 the noise-weighted residuals' mean square (reduced chi-square) and tau their
integrated autocorrelation time (``residuals.correlation_time``), re-estimated at the solution and the
fit repeated until it settles: the data count as the independent evidence they are, not as n
independent samples of white sensor noise (a model error that is one trim bias over a trial is one
sample). Solver: ``scipy.optimize.least_squares`` (trust-region reflective, bounds), Jacobian by
forward differences from batched replays. Covariance (Gauss-Newton): (J^T J)^-1 of the whole stacked
residual at the solution. Bootstrap over the training trials: trials resampled with replacement
(seeded), one Gauss-Newton step from the solution per resample (linearised: no new replays).
"""
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..experiments import pool_replay as pr
from . import replays
from .defaults import PARAMS
from .params import ModelSource, ParameterError
from .report import header
from .residuals import (
    CHANNELS,
    DEFAULT_CHANNELS,
    REST_SIGMA,
    corrected_trial,
    correlation_time,
    equilibrium,
    imu_reading,
    resting_measured,
    sensor_noise,
    trial_residual,
)

FLAG_RATIO = 0.5      # posterior sigma not below this fraction of the prior sigma: not determined
FLAG_CORRELATION = 0.95
STEP = 0.05           # finite-difference step, in prior sigmas
TOL = 1e-4            # relative change of the cost or of z (prior sigmas) at which the solver stops


@dataclass
class Fit:
    """The result of ``identify``: everything fit.json holds, plus the identified MJCF text."""
    mjcf: str
    params: list
    values: np.ndarray
    sigma: np.ndarray                # reported: max(Gauss-Newton, bootstrap) with >= 5 trials, else GN
    sigma_gn: np.ndarray
    sigma_bootstrap: np.ndarray
    correlation: np.ndarray
    fitted: list                     # names fitted (the others held at their prior)
    flagged: dict                    # name -> why it was held at its prior
    train: list
    validate: list
    resting: list
    channels: tuple
    noise: dict
    kappa: float
    tau: float
    chi2: float
    per_trial: dict                  # id -> {"set", "before": {...}, "after": {...}}
    rest_metrics: dict
    solver: dict
    identified_xml: str = ""
    wall_s: float = 0.0
    history: list = field(default_factory=list)

    def value(self, name):
        return float(self.values[[p.name for p in self.params].index(name)])

    def summary(self):
        """Means of the per-trial RMSE (deg) per set, before and after."""
        out = {}
        for which in ("train", "validate"):
            ids = [i for i, m in self.per_trial.items() if m["set"] == which]
            for k in ("pitch_rmse_deg", "roll_rmse_deg"):
                for when in ("before", "after"):
                    vals = [self.per_trial[i][when][k] for i in ids]
                    out[f"{which}_{k}_{when}"] = float(np.mean(vals)) if vals else None
        return out


class _Problem:
    """Residuals and their Jacobian as functions of z, with every replay batched."""

    def __init__(self, source, params, trials, rest, channels, noise, threads, backend, say):
        self.source, self.params, self.trials, self.rest = source, params, trials, rest
        self.channels, self.noise, self.say = channels, noise, say
        self.threads, self.backend = threads, backend
        self.mean = np.array([p.mean for p in params])
        self.scale = np.array([p.sigma for p in params])
        self.lb = (np.array([p.lower for p in params]) - self.mean) / self.scale
        self.ub = (np.array([p.upper for p in params]) - self.mean) / self.scale
        self.model_idx = [i for i, p in enumerate(params) if p.kind not in ("imu", "time_offset")]
        self.imu_idx = {p.target[0]: i for i, p in enumerate(params) if p.kind == "imu"}
        self.offset_idx = {p.target[0]: i for i, p in enumerate(params) if p.kind == "time_offset"}
        self.n, self.duration = {}, {}
        for t in trials:
            off = params[self.offset_idx[t.id]] if t.id in self.offset_idx else None
            margin = 0.0 if off is None else max(abs(off.lower), abs(off.upper))
            g = pr.grid(t)
            g = g[g <= t.t_end - margin - 1e-9] if margin else g
            if len(g) < 10:
                raise ValueError(f"trial {t.id}: only {len(g)} samples to compare (IMU record "
                                 f"{t.t_end:.2f} s)")
            self.n[t.id], self.duration[t.id] = len(g), float(g[-1])
        self._cache, self._xml, self._eq = {}, {}, {}
        self.replays = 0
        self.kappa = 1.0

    # -- one point ------------------------------------------------------------------------------
    def theta(self, z):
        return self.mean + self.scale * z

    def xml(self, theta):
        key = tuple(theta[self.model_idx])
        if key not in self._xml:
            self._xml[key] = self.source.xml([self.params[i] for i in self.model_idx], key)
        return self._xml[key]

    def imu(self, theta):
        return tuple(float(theta[self.imu_idx[i]]) if i in self.imu_idx else 0.0 for i in (0, 1))

    def variant(self, trial, theta):
        off = float(theta[self.offset_idx[trial.id]]) if trial.id in self.offset_idx else 0.0
        r, p = self.imu(theta)
        return corrected_trial(trial, imu_roll=r, imu_pitch=p, time_offset=off)

    def rest_residual(self, theta):
        xml = self.xml(theta)
        r, p = self.imu(theta)
        out = []
        for rest in self.rest:
            key = (xml, rest.name)
            if key not in self._eq:
                self._eq[key] = equilibrium(xml, rest.q, x0=rest.rpy[:2])
            out.append((resting_measured(rest, r, p) - self._eq[key]) / REST_SIGMA)
        return np.concatenate(out) if out else np.zeros(0)

    def evaluate(self, points):
        """[(blocks {trial id: (channels, n) raw residual}, rest residual)] of each (z, trial ids) point,
        all replays in one batch."""
        jobs, where = [], []
        for k, (z, ids) in enumerate(points):
            th = self.theta(z)
            for t in self.trials:
                if t.id in ids:
                    jobs.append(replays.Job(self.xml(th), self.variant(t, th), self.duration[t.id]))
                    where.append((k, t.id))
        sims = replays.run(jobs, threads=self.threads, backend=self.backend) if jobs else []
        self.replays += len(jobs)
        self.say(f"    {len(jobs)} replays ({self.replays} so far)")
        out = [({}, self.rest_residual(self.theta(z))) for z, _ in points]
        for (k, tid), sim in zip(where, sims):
            out[k][0][tid] = trial_residual(sim, self.n[tid], self.channels, self.noise)
        return out

    def base(self, z):
        key = np.asarray(z, float).tobytes()
        if key not in self._cache:
            self._cache[key] = self.evaluate([(np.asarray(z, float), {t.id for t in self.trials})])[0]
        return self._cache[key]

    # -- the stacked residual and its Jacobian --------------------------------------------------------
    def data_vector(self, blocks):
        return np.concatenate([blocks[t.id].ravel() for t in self.trials])

    def stacked(self, z, free):
        blocks, rest = self.base(z)
        return np.concatenate((self.data_vector(blocks) / math.sqrt(self.kappa), rest, z[free]))

    def jacobian(self, z, free):
        """(raw data Jacobian, rest Jacobian) d r / d z over the free parameters: forward differences,
        every perturbed replay in one batch; a time offset perturbs its own trial only."""
        key = (np.asarray(z, float).tobytes(), tuple(free))
        if key in self._cache:
            return self._cache[key]
        blocks0, rest0 = self.base(z)
        cols = np.nonzero(free)[0]
        points, steps = [], []
        for j in cols:
            h = STEP if z[j] + STEP <= self.ub[j] else -STEP
            zp = np.array(z, float)
            zp[j] += h
            p = self.params[j]
            points.append((zp, {p.target[0]} if p.kind == "time_offset" else {t.id for t in self.trials}))
            steps.append(h)
        res = self.evaluate(points)
        d0 = self.data_vector(blocks0)
        Jd = np.zeros((d0.size, len(cols)))
        Jr = np.zeros((rest0.size, len(cols)))
        for c, ((blocks, rest), h) in enumerate(zip(res, steps)):
            full = {t.id: blocks.get(t.id, blocks0[t.id]) for t in self.trials}
            Jd[:, c] = (self.data_vector(full) - d0) / h
            Jr[:, c] = (rest - rest0) / h
        self._cache[key] = (Jd, Jr)
        return Jd, Jr

    def stacked_jacobian(self, z, free):
        Jd, Jr = self.jacobian(z, free)
        return np.vstack((Jd / math.sqrt(self.kappa), Jr, np.eye(int(np.sum(free)))))

    # -- noise level -----------------------------------------------------------------------------------
    def misfit(self, z, n_free):
        """(kappa, s^2, tau) of the data residuals at z."""
        blocks, _ = self.base(z)
        d = self.data_vector(blocks)
        s2 = float(d @ d) / max(1, d.size - n_free)
        w = np.array([float(np.sum(b[c] ** 2)) for b in blocks.values() for c in range(len(self.channels))])
        taus = np.array([correlation_time(b[c]) for b in blocks.values() for c in range(len(self.channels))])
        tau = float(np.sum(w * taus) / np.sum(w)) if np.sum(w) > 0 else 1.0
        return max(s2 * tau, 1e-300), s2, tau


def identify(mjcf, train, validate=(), params=None, *, priors=None, bounds=None, resting=(),
             channels=DEFAULT_CHANNELS, noise=None, threads=None, max_nfev=5, bootstrap=200, seed=0,
             backend=None, progress=None):
    """Fit ``params`` (names, ``params.ModelSource.names``; default ``defaults.PARAMS``) of the MJCF
    ``mjcf`` (a path or a shipped name) to the ``train`` trials (``pool_replay.Trial`` objects or specs),
    check it on ``validate``; ``resting``: ``residuals.Resting`` recordings whose mean attitude the
    model's static equilibrium must reproduce. Returns a ``Fit``. Everything is checked before the
    first replay; the same inputs give the same ``Fit`` bit for bit (the replays are deterministic
    whatever ``threads``; the bootstrap uses ``seed``)."""
    from scipy.optimize import least_squares  # optional dependency (the identify extra)
    t0 = time.perf_counter()
    say = progress or (lambda s: None)
    source = ModelSource(mjcf)
    train = [t if isinstance(t, pr.Trial) else pr.load_trial(t) for t in train]
    validate = [t if isinstance(t, pr.Trial) else pr.load_trial(t) for t in validate]
    if not train:
        raise ValueError("identify: no training trial given")
    ids = [t.id for t in train] + [t.id for t in validate]
    if len(set(ids)) != len(ids):
        both = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"identify: trials given twice or on both sides of the split: {both}")
    channels = tuple(channels)
    bad = [c for c in channels if c not in CHANNELS]
    if bad or not channels or len(set(channels)) != len(channels):
        raise ValueError(f"identify: channels must be distinct names of {CHANNELS}, got {list(channels)}")
    for name, v, least in (("max_nfev", max_nfev, 1), ("bootstrap", bootstrap, 0), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
            raise ValueError(f"identify: {name} must be a whole number >= {least}, got {v!r}")
    plist = source.select(PARAMS if params is None else params, trials=[t.id for t in train], priors=priors,
                          bounds=bounds)
    est = sensor_noise(train, list(resting))
    noise = {**est, **(noise or {})}
    for c in channels:
        if not (np.isfinite(noise.get(c, np.nan)) and noise[c] > 0):
            raise ValueError(f"identify: noise of channel {c} must be > 0, got {noise.get(c)}")
    say(f"identify: {len(plist)} parameters, {len(train)} training and {len(validate)} validation trials, "
        f"{len(resting)} resting recordings; noise " +
        ", ".join(f"{c} {np.degrees(noise[c]) if c in ('roll', 'pitch') else noise[c]:.3g}"
                  f"{' deg' if c in ('roll', 'pitch') else ' m'}" for c in channels))
    prob = _Problem(source, plist, train, list(resting), channels, noise, threads, backend, say)
    P = len(plist)
    z = np.zeros(P)
    free = np.ones(P, bool)
    flagged, history = {}, []
    kappa, s2, tau = prob.misfit(z, P)
    prob.kappa = kappa
    nfev = 0
    for rnd in range(8):
        fr = free.copy()

        def fun(x, fr=fr):
            zz = np.zeros(P)
            zz[fr] = x
            return prob.stacked(zz, fr)

        def jac(x, fr=fr):
            zz = np.zeros(P)
            zz[fr] = x
            return prob.stacked_jacobian(zz, fr)

        if fr.any():
            res = least_squares(fun, z[fr], jac=jac, bounds=(prob.lb[fr], prob.ub[fr]), method="trf",
                                x_scale=1.0, max_nfev=max_nfev, ftol=TOL, xtol=TOL, gtol=1e-8)
            z = np.zeros(P)
            z[fr] = res.x
            nfev += res.nfev
            status = res.status
        else:
            status = 1
        kappa_new, s2, tau = prob.misfit(z, int(fr.sum()))
        prob.kappa = kappa_new
        cov = _covariance(prob, z, fr)
        ratio = np.sqrt(np.diag(cov))
        corr = cov / np.outer(ratio, ratio)
        names = [plist[i].name for i in np.nonzero(fr)[0]]
        new = _flags(names, ratio, corr)
        history.append(dict(round=rnd, kappa=kappa_new, s2=s2, tau=tau, nfev=nfev, status=int(status),
                            held=sorted(new), values={n: float(v) for n, v in
                                                      zip(names, prob.theta(z)[fr])}))
        say(f"  round {rnd}: {int(fr.sum())} free, cost {0.5 * float(np.sum(prob.stacked(z, fr) ** 2)):.4g}, "
            f"kappa {kappa_new:.3g} (s2 {s2:.3g}, tau {tau:.3g} samples), {prob.replays} replays"
            + (f"; held at prior: {', '.join(new)}" if new else ""))
        if new:
            for n, why in new.items():
                i = [p.name for p in plist].index(n)
                free[i] = False
                z[i] = 0.0
                flagged[n] = why
            kappa = kappa_new
            continue
        if abs(math.log(kappa_new / kappa)) > math.log(1.25) or status == 0:   # or out of evaluations
            kappa = kappa_new
            continue
        break
    theta = prob.theta(z)
    cov = _covariance(prob, z, free) if free.any() else np.zeros((0, 0))
    sig_gn = np.array([p.sigma for p in plist])
    sig_bs = np.full(P, np.nan)
    corr_full = np.eye(P)
    fi = np.nonzero(free)[0]
    if fi.size:
        sd = np.sqrt(np.diag(cov))
        sig_gn[fi] = sd * prob.scale[fi]
        corr_full[np.ix_(fi, fi)] = cov / np.outer(sd, sd)
        if bootstrap:
            sig_bs[fi] = _bootstrap(prob, z, free, bootstrap, seed) * prob.scale[fi]
    use_bs = len(train) >= 5 and bootstrap > 1     # with fewer trials the resamples say little
    sigma = np.where(free, np.fmax(sig_gn, np.nan_to_num(sig_bs)), sig_gn) if use_bs else sig_gn.copy()
    fitted = [plist[i].name for i in fi]
    say(f"identify: fitted {', '.join(f'{plist[i].name} = {theta[i]:.5g} +- {sigma[i]:.2g}' for i in fi)}")
    per_trial, rest_metrics = _report(prob, source, train, validate, z, theta, say)
    fit = Fit(mjcf=str(source.path), params=plist, values=theta, sigma=sigma, sigma_gn=sig_gn,
              sigma_bootstrap=sig_bs, correlation=corr_full, fitted=fitted, flagged=flagged,
              train=[t.id for t in train], validate=[t.id for t in validate],
              resting=[r.name for r in resting],
              channels=channels, noise=noise, kappa=prob.kappa, tau=tau, chi2=s2, per_trial=per_trial,
              rest_metrics=rest_metrics, history=history,
              solver=dict(method="scipy.optimize.least_squares trf", nfev=nfev, max_nfev=max_nfev,
                          replays=prob.replays, step_prior_sigmas=STEP, bootstrap=bootstrap, seed=seed))
    fit.identified_xml = source.xml([plist[i] for i in prob.model_idx], theta[prob.model_idx],
                                    header=header(fit))
    fit.wall_s = time.perf_counter() - t0
    return fit


def _covariance(prob, z, free):
    J = prob.stacked_jacobian(z, free)
    return np.linalg.inv(J.T @ J)


def _flags(names, ratio, corr):
    """{name: why} of the free parameters the data do not determine (one of each too-correlated pair:
    the less determined)."""
    out = {}
    for i, n in enumerate(names):
        if ratio[i] >= FLAG_RATIO:
            out[n] = f"posterior sigma {ratio[i]:.2f} x the prior's (not below {FLAG_RATIO})"
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(corr[i, j]) > FLAG_CORRELATION and names[i] not in out and names[j] not in out:
                k, o = (i, j) if ratio[i] >= ratio[j] else (j, i)
                out[names[k]] = f"correlation {corr[i, j]:+.3f} with {names[o]}"
    return out


def _bootstrap(prob, z, free, B, seed):
    """Sigma (prior-sigma units) of the free parameters over B trial resamples, one Gauss-Newton step
    each from the solution (the per-trial residuals and Jacobian rows at the solution, reweighted)."""
    blocks, rest = prob.base(z)
    Jd, Jr = prob.jacobian(z, free)
    k = math.sqrt(prob.kappa)
    rows, start = [], 0
    for t in prob.trials:
        n = blocks[t.id].size
        rows.append((blocks[t.id].ravel() / k, Jd[start:start + n] / k))
        start += n
    H_t = np.array([J.T @ J for _, J in rows])
    g_t = np.array([J.T @ r for r, J in rows])
    H0 = Jr.T @ Jr + np.eye(Jr.shape[1])
    g0 = Jr.T @ rest + z[free]
    rng = np.random.default_rng(seed)
    n = len(rows)
    lb, ub = prob.lb[free], prob.ub[free]
    draws = []
    for _ in range(B):
        w = rng.multinomial(n, np.full(n, 1.0 / n)).astype(float)
        H = H0 + np.tensordot(w, H_t, 1)
        g = g0 + np.tensordot(w, g_t, 1)
        draws.append(np.clip(z[free] - np.linalg.solve(H, g), lb, ub))
    return np.std(np.array(draws), axis=0, ddof=1) if B > 1 else np.zeros(int(free.sum()))


def attitude_rmse(sim, trial, imu=(0.0, 0.0), time_offset=0.0):
    """Roll and pitch RMSE (deg) of what the IMU would read on the simulated vehicle (its attitude
    turned by the mount ``imu``) against the IMU as logged (its clock corrected by ``time_offset``)."""
    meas = pr.measured(corrected_trial(trial, time_offset=time_offset), sim["t"])["rpy"]
    pred = imu_reading(sim["eta"][:, 3:6], *imu)
    return dict(roll_rmse_deg=math.degrees(pr.rmse(pred[:, 0], meas[:, 0])),
                pitch_rmse_deg=math.degrees(pr.rmse(pred[:, 1], meas[:, 1])))


def _report(prob, source, train, validate, z, theta, say):
    """Per-trial RMSE before (the file's model, no mount) and after (the fit) on both sets, and the
    resting attitudes."""
    nominal = source.xml([], [])
    fitted = prob.xml(theta)
    imu = prob.imu(theta)
    trials = train + validate
    jobs = [replays.Job(nominal, t, t.t_end) for t in trials]
    jobs += [replays.Job(fitted, corrected_trial(t, imu_roll=imu[0], imu_pitch=imu[1],
                                               time_offset=_offset(prob, t, theta)), t.t_end) for t in trials]
    say(f"identify: replaying {len(trials)} trials before and after the fit")
    sims = replays.run(jobs, threads=prob.threads, backend=prob.backend)
    prob.replays += len(jobs)
    per = {}
    for i, t in enumerate(trials):
        before = _trim(sims[i], t)
        after = _trim(sims[len(trials) + i], t)
        per[t.id] = {"set": "train" if i < len(train) else "validate",
                     "before": attitude_rmse(before, t),
                     "after": attitude_rmse(after, t, imu, _offset(prob, t, theta))}
    rest = {}
    for r in prob.rest:
        eq0 = equilibrium(nominal, r.q, x0=r.rpy[:2])
        eq1 = equilibrium(fitted, r.q, x0=r.rpy[:2])
        read0 = imu_reading(np.array([eq0[0], eq0[1], 0.0]))
        read1 = imu_reading(np.array([eq1[0], eq1[1], 0.0]), *imu)
        rest[r.name] = {"measured_deg": np.degrees(r.rpy[:2]).tolist(),
                        "before_deg": np.degrees(read0).tolist(), "after_deg": np.degrees(read1).tolist(),
                        "error_before_deg": np.degrees(read0 - r.rpy[:2]).tolist(),
                        "error_after_deg": np.degrees(read1 - r.rpy[:2]).tolist()}
    return per, rest


def _offset(prob, trial, theta):
    return float(theta[prob.offset_idx[trial.id]]) if trial.id in prob.offset_idx else 0.0


def _trim(sim, trial):
    """The replay on the trial's own comparison grid (a batch may have run it longer)."""
    n = len(pr.grid(trial))
    return {k: sim[k][:n] for k in ("t", "eta")}


__all__ = ["Fit", "identify", "attitude_rmse", "ParameterError"]
