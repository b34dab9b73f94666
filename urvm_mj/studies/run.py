"""``run_study``: a study's samples into DIR/NAME (resumable), then its summary and figures;
``replay``: one sample again, alone, with its full outputs.

Every option is checked before anything is claimed on disk or run (tests/studies/test_study_options.py):
the values, a ``duration`` shorter than the plant step of the study's runs, a Ray that cannot be
reached, a folder that cannot be written, a damaged or foreign file in it.
"""
import math
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import loop
from ..checks import run_steps
from ..experiments.output import ExperimentOutput, OutputError
from ..plotting import pyplot as _pyplot
from ..records import ExperimentResult
from .engines import Progress, reach_ray, run_local, run_ray
from .library import STUDIES
from .results import Folder, columns, read_config, read_table, summary, write_json
from .spaces import index_of
from .study import Study, StudyError, make_row

MAX_SEED = (1 << 63) - 1


def registry():
    return STUDIES


def get(name):
    if isinstance(name, Study):
        return name
    studies = registry()
    if name not in studies:
        raise StudyError(f"unknown study {name!r}; studies: {', '.join(studies)}")
    return studies[name]


def _with_duration(study, duration):
    if duration is None:
        return study
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            math.isfinite(duration) and duration > 0):
        raise StudyError(f"--duration must be a positive number of seconds, got {duration!r}")
    return replace(study, duration=float(duration))


def _whole(value, option, minimum=1):
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < minimum):
        raise StudyError(f"{option} must be a whole number >= {minimum}, got {value!r}")
    return value


def _flag(value, name):
    if not isinstance(value, bool):
        raise StudyError(f"run_study: {name} must be True or False, got {type(value).__name__} {value!r}")
    return value


def _check_steps(study, given, seed):
    """Refuse a duration shorter than one plant step of the study's runs (their Scenarios are built
    for sample 0: a builder that takes the asked duration only where the study's own works is refused
    with its words; one that fails either way is that sample's row)."""
    index, s, params = study.sample(0, seed)
    try:
        cases = study.scenarios(params, s, study.duration)
    except ValueError as e:
        if given is None:
            return
        try:
            given.scenarios(params, s, given.duration)
        except Exception:
            return
        raise StudyError(f"--duration {study.duration:g}: {e}") from None
    except Exception:
        return
    for case, sc in (cases.items() if isinstance(cases, dict) else ()):
        dt = getattr(sc, "timestep", None)
        if isinstance(dt, (int, float)) and dt > 0:
            try:
                run_steps(study.duration, dt, "--duration")
            except ValueError as e:
                raise StudyError(f"study {study.name!r} ({case} run): {e}") from None


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study: the finished parts are on disk; ``--resume`` completes the run."""


def run_study(name, out, *, samples=None, seed=0, workers=None, ray=None, resume=False, overwrite=False,
              duration=None, chunk=None, progress=True, stream=None):
    """Run study ``name`` (a registered name or a Study) into ``out``/NAME; returns (folder, summary).

    workers: threads (local) or the local Ray's CPUs (``ray="auto"``); ray: None (local engine),
    "auto" (a local Ray started for this run) or a cluster address; resume: finish the run in the
    folder (same samples and seed); overwrite: start again; duration: override every run's duration;
    chunk: samples per part (a whole number >= 1; None: the engine's default).
    Every argument, the Ray address and the folder are checked before anything is claimed or run (a
    ``StudyError`` naming the option or the file); a run that fails before its first part leaves no
    folder it created.
    """
    base = get(name)
    study = _with_duration(base, duration)
    n = study.sample_count(samples)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise StudyError(f"--seed must be a whole number in [0, 2**63), got {seed!r}")
    _whole(workers, "--workers")
    _whole(chunk, "--chunk")
    for flag, value in (("resume", resume), ("overwrite", overwrite), ("progress", progress)):
        _flag(value, flag)
    if resume and overwrite:
        raise StudyError("--resume and --overwrite exclude each other")
    if not isinstance(out, (str, os.PathLike)):
        raise StudyError(f"--out must be a folder path, got {type(out).__name__} {out!r}")
    _check_steps(study, None if duration is None else base, seed)
    if ray is not None:
        reach_ray(ray)
    mode = "resume" if resume else "overwrite" if overwrite else "new"
    stream = stream or sys.stderr
    with Folder(out, study, seed, n, mode=mode) as folder:
        done = folder.done()
        todo = (study.sample(i, seed) for i in range(n) if i not in done)
        if progress:
            engine = "local" if ray is None else f"ray ({ray})"
            print(f"{study.name}: {n - len(done)} of {n} samples to run ({len(done)} already in "
                  f"{folder.path}), engine {engine}", file=stream, flush=True)
        prog = Progress(study.name, n, done=len(done), stream=stream, enabled=progress)

        def on_rows(rows):
            folder.write_part(rows)
            prog.update(len(rows))

        try:
            if ray is None:
                run_local(study, todo, on_rows, workers=workers, chunk=chunk)
            else:
                run_ray(study, todo, on_rows, address=ray, workers=workers, chunk=chunk)
        except KeyboardInterrupt:
            prog.close()
            have = len(folder.done())
            raise StudyInterrupted(f"{study.name}: interrupted with {have} of {n} samples in {folder.path}; "
                                   f"finish with --resume") from None
        prog.close()
        table = read_table(folder.path, study)
        idx = table.column("index").to_pylist()
        if idx != list(range(n)):
            missing = sorted(set(range(n)) - set(idx))
            extra = sorted(set(idx) - set(range(n)))
            raise StudyError(f"{folder.path}: after the run, samples missing: {missing[:10]}, samples beyond "
                             f"--samples {n}: {extra[:10]} (another run wrote into the folder?)")
        summ = summary(study, table, n)
        write_json(folder.path / "metrics.json", summ)
        plt = _pyplot()
        if plt is not None and study.figures is not None:
            study.figures(columns(table), folder.path, plt)
        elif plt is None and progress:
            print("  (matplotlib not installed: no PNG figures; pip install 'urvm-mj[plot]')", file=stream)
    return folder.path, summ


# -- replay -------------------------------------------------------------------------------------
def _same(a, b):
    """Equal bits for a table cell: the same type and value, NaN equal to NaN."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def replay(folder, sample, out, *, overwrite=False, record=None):
    """Run sample ``sample`` (an id such as 's000042') of the study in ``folder`` (DIR/NAME) again, alone,
    and write ``out``/NAME-ID/ (CASE.npz per run, metrics.json with the stored and replayed rows and
    whether they are identical, figures; ``record(result, path)``: also a Rerun recording there).
    Returns (path, ExperimentResult, identical).

    ``out``/NAME-ID is claimed as an experiment's folder is (``experiments.output``): an existing
    non-empty one is refused unless ``overwrite``, one that cannot be written is refused before the
    replay runs, and the folder appears whole, when the replay has finished, or not at all."""
    folder = Path(folder)
    index = index_of(sample)
    _flag(overwrite, "overwrite")
    cfg = read_config(folder)
    study = _with_duration(get(cfg["study"]), cfg.get("duration"))
    cols = read_table(folder, study).to_pylist()
    stored = next((r for r in cols if r["index"] == index), None)
    if stored is None:
        raise StudyError(f"{folder} has no row {sample!r} (it holds {len(cols)} rows)")
    index, seed, params = study.sample(index, int(cfg["seed"]))
    moved = {k: (stored[k], v) for k, v in params.items() if not _same(stored[k], v)}
    if seed != stored["seed"] or moved:
        raise StudyError(f"{sample}: the study's space no longer gives the stored parameters "
                         f"({moved or 'seed'}); the code changed since the run")
    try:       # claimed (or refused: not empty, not writable, busy) before the replay runs
        with ExperimentOutput(out, f"{study.name}-{sample}", overwrite=overwrite) as claim:
            result, identical = _replay_into(claim.path, study, sample, index, seed, params, stored, record)
    except OutputError as e:
        raise StudyError(str(e)) from None
    return claim.final, result, identical


def _replay_into(dest, study, sample, index, seed, params, stored, record):
    cases = study.scenarios(params, seed, study.duration)
    outcomes = {case: loop.run(sc, keep=True) for case, sc in cases.items()}
    row = make_row(study, index, seed, params, outcomes)
    identical = all(_same(row[k], stored[k]) for k in study.columns if k != "wall_s")
    for case, o in outcomes.items():
        if o.series:
            np.savez(dest / f"{case}.npz", **o.series)
    write_json(dest / "metrics.json", {"study": study.name, "id": sample, "params": params, "seed": seed,
                                       "stored": stored, "replayed": row, "identical": identical,
                                       "status": {c: o.status for c, o in outcomes.items()},
                                       "messages": {c: o.message for c, o in outcomes.items() if o.message}})
    plt = _pyplot()
    if plt is not None:
        _replay_figure(outcomes, dest, plt, f"{study.name} {sample}")
    free = next((o.plant for o in outcomes.values() if o.plant is not None and o.scenario.case != "fixed"),
                None) or next(iter(outcomes.values())).plant
    series = {c: o.series for c, o in outcomes.items() if o.series}
    result = ExperimentResult(f"{study.name}-{sample}", series, row,
                              model=free.model if free is not None else None,
                              ideal_case="fixed" if "fixed" in outcomes else None,
                              info={"dofs": ["x", "y", "psi"]})
    if record is not None:
        record(result, dest / "recording.rrd")
    return result, identical


def _replay_figure(outcomes, dest, plt, title):
    runs = {c: o.series for c, o in outcomes.items() if o.series and "error_body" in o.series}
    if not runs:
        return
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for case, s in runs.items():
        for a, (j, lab) in zip(ax, ((0, "x (m)"), (1, "y (m)"), (5, "psi (rad)"))):
            a.plot(s["t"], s["error_body"][:, j], label=case)
            a.set_ylabel(lab)
    ax[0].legend(fontsize=8)
    ax[0].set_title(f"{title}: vehicle error in the body frame")
    ax[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(dest / "vehicle_error.png", dpi=110)
    plt.close(fig)
