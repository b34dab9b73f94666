"""``BatchEnv``: n copies of one task stepped together, one ``step(actions[n, ...])``.

    from urvm_mj.env.batch import BatchEnv
    b = BatchEnv("station_keeping", 8, seeds=range(8), threads=2)
    obs = b.reset()                                  # dict of (8, ...) arrays
    step = b.step(np.zeros((8, 4)))                  # BatchStep(step_type, reward, discount, observation)

Each copy is a ``urvm_mj.env.load`` environment of its own (its Plant, task and seeded ``random``);
``step`` checks every copy's action, then steps the copies' physics across ``threads`` (the
compiled loop releases the GIL: ``URVMPhysics.set_compiled_inputs``) and assembles the
observations and rewards vectorised over the copies (``batch_observation`` / ``batch_reward`` of
the task, elementwise formulas: every row is bit for bit what the copy alone returns, whatever the
thread count).

Auto-reset (dm_env's convention, Gymnasium's "next step"): a copy whose step was LAST is reset by
the *following* ``step``, which ignores that copy's action and returns its first observation with
step_type FIRST, reward 0 and discount 1 (dm_env gives None for both at FIRST: arrays need numbers).
"""
import collections
import copy
import os
from concurrent.futures import ThreadPoolExecutor

import dm_env
import numpy as np
from dm_control.rl import control

from ..checks import count
from ..loop import native as cl
from ..plant import Plant

BatchStep = collections.namedtuple("BatchStep", "step_type reward discount observation")
FIRST, MID, LAST = (int(s) for s in (dm_env.StepType.FIRST, dm_env.StepType.MID, dm_env.StepType.LAST))


def _seeds(seeds, n, what):
    if seeds is None:
        return [None] * n
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        return [int(seeds) + i for i in range(n)]          # Gymnasium's vector convention: seed + i
    seeds = list(seeds)
    if len(seeds) != n:
        raise ValueError(f"BatchEnv: {what} must be None, one seed (copy i gets seed + i) or {n} seeds, "
                         f"got {len(seeds)}")
    return seeds


class BatchEnv:
    """n copies of ``urvm_mj.env.load(task_name, ...)``.

    seeds: None (fresh entropy per copy), one seed (copy i gets ``random`` = seed + i) or n seeds
      (the task's ``random`` of each copy).
    task_kwargs, environment_kwargs: as ``env.load`` (every copy the same; ``random`` is given by
      ``seeds``; a ``plant`` is deep-copied per copy).
    threads: None (min(n, cpu count)) or how many threads step the copies' physics.
    """

    def __init__(self, task_name, n, *, seeds=None, task_kwargs=None, environment_kwargs=None, threads=None):
        from . import load
        self.n = count(n, "BatchEnv: n (number of copies)", minimum=1)
        kw = dict(task_kwargs or {})
        if "random" in kw:
            raise ValueError("BatchEnv: give the copies' seeds with seeds=..., not task_kwargs['random']")
        plant = kw.pop("plant", None)
        if plant is not None and not isinstance(plant, Plant):
            raise TypeError(f"BatchEnv: task_kwargs['plant'] must be a urvm_mj.Plant, got "
                            f"{type(plant).__name__}")
        self.envs = []
        for s in _seeds(seeds, self.n, "seeds"):
            extra = {} if plant is None else {"plant": copy.deepcopy(plant)}
            self.envs.append(load(task_name, task_kwargs={**kw, **extra, "random": s},
                                  environment_kwargs=environment_kwargs))
        self.task_name = task_name
        self.tasks = [e.task for e in self.envs]
        self.physics = [e.physics for e in self.envs]
        self._cls = type(self.tasks[0])
        self._flat = self.envs[0]._flat_observation
        self.threads = min(self.n, os.cpu_count() or 1) if threads is None else \
            count(threads, "BatchEnv: threads", minimum=1)
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self._chunks = [c for c in np.array_split(np.arange(self.n), self.threads) if c.size]

    # -- specs ------------------------------------------------------------------------------
    def action_spec(self):
        """One copy's action spec (``step`` takes (n,) + its shape)."""
        return self.envs[0].action_spec()

    def observation_spec(self):
        """One copy's observation spec (observations are (n,) + each shape)."""
        return self.envs[0].observation_spec()

    def control_timestep(self):
        return self.envs[0].control_timestep()

    # -- episodes ---------------------------------------------------------------------------
    def reset(self, seeds=None):
        """Reset every copy (reseeding their tasks' ``random`` when ``seeds`` is given, as in
        ``__init__``); returns the observations, dict of (n, ...) arrays."""
        for e, s in zip(self.envs, _seeds(seeds, self.n, "reset seeds")):
            if s is not None:
                e.task._random = np.random.RandomState(s)
            e.reset()
        return self._observe()

    def step(self, actions):
        """One control step of every copy: ``actions`` (n,) + the action shape. Returns a
        ``BatchStep`` of arrays: step_type (n,) (dm_env.StepType values), reward (n,), discount (n,),
        observation (dict of (n, ...)). Copies whose previous step was LAST are reset instead (see
        the module docstring). A bad action raises before any copy's physics runs (naming the copy);
        an error while stepping (a diverged copy: dm_control's PhysicsError) names the copy and
        leaves the batch to be reset."""
        shape = (self.n,) + tuple(self.action_spec().shape)
        a = np.asarray(actions)
        if a.shape != shape:
            raise ValueError(f"BatchEnv.step: actions must have shape {shape} (copies x action), "
                             f"got {a.shape}")
        resetting = [i for i, e in enumerate(self.envs) if e._reset_next_step]
        stepping = [i for i, e in enumerate(self.envs) if not e._reset_next_step]
        if stepping:
            self._cls.batch_before_step([self.tasks[i] for i in stepping],
                                        [self.physics[i] for i in stepping], a[stepping])
        self._run(stepping)
        step_type = np.full(self.n, MID)
        reward = np.zeros(self.n)
        discount = np.ones(self.n)
        if stepping:
            reward[stepping] = self._cls.batch_reward([self.tasks[i] for i in stepping],
                                                      [self.physics[i] for i in stepping])
        for i in stepping:
            e = self.envs[i]
            e._step_count += 1
            d = 1.0 if e._step_count >= e._step_limit else self.tasks[i].get_termination(self.physics[i])
            if d is not None:
                e._reset_next_step = True
                step_type[i], discount[i] = LAST, d
        for i in resetting:
            self.envs[i].reset()
            step_type[i] = FIRST
        return BatchStep(step_type, reward, discount, self._observe())

    def _run(self, stepping):
        idx = set(stepping)
        chunks = [[i for i in c if i in idx] for c in self._chunks]
        chunks = [c for c in chunks if c]
        if self._pool is not None and len(chunks) >= 2 and self._run_compiled(chunks):
            return
        if self._pool is None or len(chunks) < 2:
            for c in chunks:
                self._step_copies(c)
            return
        futures = [self._pool.submit(self._step_copies, c) for c in chunks[1:]]
        errors = []
        try:
            self._step_copies(chunks[0])      # this thread steps one chunk itself
        except Exception as err:
            errors.append(err)
        for f in futures:                     # every thread done before anything is raised
            try:
                f.result()
            except Exception as err:
                errors.append(err)
        if errors:
            raise errors[0]

    def _run_compiled(self, chunks):
        """The compiled path on threads: every copy's inputs written here, then each chunk's loops in
        one foreign call per thread (the workers run no Python: no GIL handoffs while they step),
        then every copy's bookkeeping here. False (nothing done) unless every copy is compiled."""
        loops = [[self.envs[i].physics.compiled_loop() for i in c] for c in chunks]
        if any(lp is None for c in loops for lp in c):
            return False
        n = self.envs[chunks[0][0]]._n_sub_steps
        futures = [self._pool.submit(cl.run_batch, c, n) for c in loops[1:]]
        whys = [cl.run_batch(loops[0], n)] + [f.result() for f in futures]
        for c, lc, wc in zip(chunks, loops, whys):
            self._finish(c, lc, wc)
        return True

    def _finish(self, copies, loops, whys):
        """After the compiled loops ran: every copy's bookkeeping (``compiled_done``, ``after_step``)."""
        self._each(copies, lambda e, k: e.physics.compiled_done(loops[k], whys[k]))

    def _each(self, copies, advance):
        """``advance(env, k)`` and ``after_step`` for the k-th of ``copies``; an error names the copy."""
        for k, i in enumerate(copies):
            e = self.envs[i]
            try:
                advance(e, k)
                e.task.after_step(e.physics)
            except control.PhysicsError as err:
                raise control.PhysicsError(f"BatchEnv copy {i}: {err}") from err
            except Exception as err:
                err.add_note(f"BatchEnv: copy {i}")
                raise

    def _step_copies(self, copies):
        loops = [self.envs[i].physics.compiled_loop() for i in copies]
        if loops and all(lp is not None for lp in loops):     # the compiled path: one foreign call
            self._finish(copies, loops, cl.run_batch(loops, self.envs[copies[0]]._n_sub_steps))
        else:
            self._each(copies, lambda e, k: e.physics.step(e._n_sub_steps))

    def _observe(self):
        obs = self._cls.batch_observation(self.tasks, self.physics)
        if self._flat:
            flat = np.concatenate([np.asarray(v, dtype=float).reshape(self.n, -1) for v in obs.values()],
                                  axis=1)
            return collections.OrderedDict([(control.FLAT_OBSERVATION_KEY, flat)])
        return obs

    def close(self):
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
