"""Many replays at once: (model, trial) jobs run through ``pool_replay.replay_many``, one call per
distinct model (``replay_many`` compiles its model once and runs that model's trials on the compiled
loop's thread pool), results in the order of the jobs."""
from dataclasses import dataclass

from ..experiments import pool_replay as pr


@dataclass(frozen=True)
class Job:
    mjcf: str           # the MJCF text
    trial: object       # a pool_replay.Trial (possibly corrected, residuals.corrected_trial)
    duration: float     # seconds replayed (the comparison window)


def run(jobs, *, threads=None, backend=None):
    """The ``sim`` dict of every job (``replay_many``'s first element), in the order of ``jobs``; a
    job may get more samples than its ``duration`` (its group's longest)."""
    groups = {}
    for i, job in enumerate(jobs):
        groups.setdefault(job.mjcf, []).append(i)
    out = [None] * len(jobs)
    for mjcf, idx in groups.items():
        # one duration per call: the longest; callers read each job's own first samples
        res = pr.replay_many([jobs[i].trial for i in idx], mjcf=mjcf, threads=threads,
                             duration=max(jobs[i].duration for i in idx), backend=backend)
        for i, (sim, _ghost, _metrics) in zip(idx, res):
            out[i] = sim
    return out
