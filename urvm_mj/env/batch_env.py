"""``BatchEnv``: n copies of one task stepped together, one ``step(actions[n, ...])``.

    from urvm_mj.env.batch_env import BatchEnv
    b = BatchEnv("station_keeping", 8, seeds=range(8), threads=2)
    obs = b.reset()                                  # dict of (8, ...) arrays
    step = b.step(np.zeros((8, 4)))                  # BatchStep(step_type, reward, discount, observation)

Each copy is a ``urvm_mj.env.load`` environment of its own (its Plant, task and seeded ``random``);
``step`` checks every copy's action, then steps the copies' physics across ``threads`` and
assembles the observations and rewards vectorised over the copies (elementwise formulas: every row
is bit for bit what the copy alone returns, whatever the thread count).

The compiled batch (every copy on the compiled loop, ``URVMPhysics.set_compiled_inputs``, and a
task whose ``batch_rows`` gives the loops' input rows: station_keeping, station_keeping_wrench):
one foreign call per step writes the actions into the copies' loops, steps them on the C thread
pool of ``urvm_mj/native/src/urvm_pool.c`` (no GIL, no Python thread handoffs) and writes every
copy's observation and reward (``urvm_mj.env.observe``'s compiled twin of the task's formulas)
into one array, on the copy's own thread. The copies' own bookkeeping (their physics' held
inputs, their env's step count) is brought up to date when it is looked at: ``envs``, ``tasks``
and ``physics`` do that before they return. Other tasks
(reach, ee_tracking, user pilots) step copy by copy, on Python threads when there are several.

Threads, copies, signals: a BatchEnv belongs to one thread at a time (a call while another thread is
inside one raises ``urvm_mj.plant.threads.ConcurrentUse`` naming it); ``copy.deepcopy`` and pickle
give an independent BatchEnv (copies of its envs, a thread pool of its own) that steps on bit for bit
as the original would; a long step returns to Python often enough for Ctrl-C (the compiled batch's
calls are sliced, ``urvm_mj.loop.compiled_loop``).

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
from dm_control.suite import base

from ..checks import count
from ..loop import compiled_loop as cl
from ..plant import Plant
from ..plant.threads import OneThread, exclusive
from . import observe
from .suite import load
from .tasks import OBSERVE_PARAMS, URVMTask

_NO_TERMINATION, _NO_AFTER_STEP = base.Task.get_termination, base.Task.after_step

BatchStep = collections.namedtuple("BatchStep", "step_type reward discount observation")
FIRST, MID, LAST = (int(s) for s in (dm_env.StepType.FIRST, dm_env.StepType.MID, dm_env.StepType.LAST))


MAX_SEED = 2**32 - 1      # numpy.random.RandomState's largest integer seed


def _is_int(x):
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _seed(s, what):
    """None, a RandomState (used as it is) or an integer seed in [0, MAX_SEED]."""
    if s is None or isinstance(s, np.random.RandomState):
        return s
    if not _is_int(s) or not 0 <= int(s) <= MAX_SEED:
        raise ValueError(f"BatchEnv: {what} must be None or a whole number in [0, 2**32 - 1], got "
                         f"{type(s).__name__} {s!r}")
    return int(s)


def _seeds(seeds, n, what):
    if seeds is None:
        return [None] * n
    if _is_int(seeds):                   # Gymnasium's vector convention: copy i gets seed + i
        _seed(seeds, what)
        return [_seed(int(seeds) + i, f"{what} + {i} (copy {i}'s seed)") for i in range(n)]
    try:
        if isinstance(seeds, (str, bytes, dict)):
            raise TypeError
        seeds = list(seeds)
    except TypeError:
        raise ValueError(f"BatchEnv: {what} must be None, one whole number (copy i gets seed + i) or "
                         f"{n} seeds, got {type(seeds).__name__} {seeds!r}") from None
    if len(seeds) != n:
        raise ValueError(f"BatchEnv: {what} must be None, one seed (copy i gets seed + i) or {n} seeds, "
                         f"got {len(seeds)}")
    return [_seed(x, f"{what}[{i}]") for i, x in enumerate(seeds)]


class BatchEnv:
    """n copies of ``urvm_mj.env.load(task_name, ...)``.

    seeds: None (fresh entropy per copy), one seed (copy i gets ``random`` = seed + i) or n seeds
      (the task's ``random`` of each copy).
    task_kwargs, environment_kwargs: as ``env.load`` (every copy the same; ``random`` is given by
      ``seeds``; a ``plant`` is deep-copied per copy).
    threads: None (min(n, cpu count)) or how many threads step the copies' physics.
    """

    def __init__(self, task_name, n, *, seeds=None, task_kwargs=None, environment_kwargs=None, threads=None):
        self.n = count(n, "BatchEnv: n (number of copies)", minimum=1)
        kw = dict(task_kwargs or {})
        if "random" in kw:
            raise ValueError("BatchEnv: give the copies' seeds with seeds=..., not task_kwargs['random']")
        plant = kw.pop("plant", None)
        if plant is not None and not isinstance(plant, Plant):
            raise TypeError(f"BatchEnv: task_kwargs['plant'] must be a urvm_mj.Plant, got "
                            f"{type(plant).__name__}")
        envs = []
        for s in _seeds(seeds, self.n, "seeds"):
            extra = {} if plant is None else {"plant": copy.deepcopy(plant)}
            envs.append(load(task_name, task_kwargs={**kw, **extra, "random": s},
                             environment_kwargs=environment_kwargs))
        self.task_name = task_name
        self.threads = min(self.n, os.cpu_count() or 1) if threads is None else \
            count(threads, "BatchEnv: threads", minimum=1)
        self._adopt(envs)
        # the episodes' bookkeeping, for every copy (written into its env by _sync)
        self._count = np.array([e._step_count for e in envs])
        self._limit = np.array([e._step_limit for e in envs], dtype=float)
        self._last = np.array([e._reset_next_step for e in envs])

    def _adopt(self, envs):
        """The batch around its copies' envs (at construction, and in a copy of the batch)."""
        self._guard = OneThread("BatchEnv")
        self._envs = envs
        self._tasks = [e.task for e in envs]
        self._physics = [e.physics for e in envs]
        self._cls = type(self._tasks[0])
        self._flat = envs[0]._flat_observation
        self._n_sub = envs[0]._n_sub_steps
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self._chunks = [c for c in np.array_split(np.arange(self.n), self.threads) if c.size]
        self._compiled = None      # the compiled batch: (Batch, observation rows, references, keys), or None
        self._stale = True         # the copies' loops may have changed (a reset, a look inside)
        self._rows = None          # the last compiled step's input rows, not yet held by the copies

    # -- copies and pickles: the envs copied (their Plants, tasks, random states), the rest rebuilt --
    _PLAIN = ("n", "task_name", "threads", "_count", "_limit", "_last")

    @exclusive
    def __getstate__(self):
        self._sync()
        self._stale = True
        return {**{k: getattr(self, k) for k in self._PLAIN}, "envs": self._envs}

    def __setstate__(self, state):
        for k in self._PLAIN:
            setattr(self, k, state[k])
        self._adopt(state["envs"])

    # -- the copies (brought up to date first) -------------------------------------------------
    @property
    @exclusive
    def envs(self):
        """The copies' environments (their bookkeeping up to date)."""
        self._sync()
        self._stale = True         # the caller may change a copy: look again before the next step
        return self._envs

    @property
    def tasks(self):
        return [e.task for e in self.envs]

    @property
    def physics(self):
        return [e.physics for e in self.envs]

    def _sync(self):
        """Each copy's state as its own env would have it after the compiled steps: its task's held
        action (``hold_row``), its physics' held inputs, its step count and reset flag."""
        for i, (e, ph) in enumerate(zip(self._envs, self._physics)):
            if self._rows is not None:
                self._tasks[i].hold_row(ph, self._rows[i])
                ph.compiled_done(ph.compiled_loop(), cl.WHY_OK)
            e._step_count = int(self._count[i])
            e._reset_next_step = bool(self._last[i])
        self._rows = None

    # -- specs ------------------------------------------------------------------------------
    def action_spec(self):
        """One copy's action spec (``step`` takes (n,) + its shape)."""
        return self._envs[0].action_spec()

    def observation_spec(self):
        """One copy's observation spec (observations are (n,) + each shape)."""
        return self._envs[0].observation_spec()

    def control_timestep(self):
        return self._envs[0].control_timestep()

    # -- episodes ---------------------------------------------------------------------------
    @exclusive
    def reset(self, seeds=None):
        """Reset every copy (reseeding their tasks' ``random`` when ``seeds`` is given, as in
        ``__init__``); returns the observations, dict of (n, ...) arrays."""
        seeds = _seeds(seeds, self.n, "reset seeds")       # all checked before any copy is reset
        self._sync()
        for i, (e, s) in enumerate(zip(self._envs, seeds)):
            if s is not None:
                e.task._random = s if isinstance(s, np.random.RandomState) else np.random.RandomState(s)
            self._reset_copy(i)
        return self._observe()

    def _reset_copy(self, i):
        self._envs[i].reset()
        self._count[i], self._last[i] = 0, False
        self._stale = True

    @exclusive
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
        if not self._last.any() and self._ready():
            fast = self._step_compiled(a)
            if fast is not None:
                return fast
        return self._step_copies(a)

    # -- the compiled batch -----------------------------------------------------------------
    def _ready(self):
        """Whether every copy steps in the compiled batch (checked again after resets and looks
        inside); builds its Batch, output array and the copies' references."""
        if not self._stale:
            return self._compiled is not None
        self._sync()
        self._stale, self._compiled = False, None
        if getattr(self._cls.batch_rows, "__func__", None) is URVMTask.batch_rows.__func__:
            return False
        loops = []
        for t, ph in zip(self._tasks, self._physics):
            lp = ph.compiled_loop() if getattr(t, "_compiled", False) else None
            if lp is None:
                return False
            loops.append(lp)
        plant = self._physics[0].plant
        keys, width = observe.layout(plant.n_joints, plant.n_thrusters)
        if not self._cls.observes_compiled() or self._cls.after_step is not _NO_AFTER_STEP:
            keys = None       # a subclass observes otherwise or acts after the step: per copy, after it
        self._compiled = (cl.Batch(loops), np.zeros((self.n, width)), self._cls.batch_references(self._tasks),
                          keys)
        return True

    def _step_compiled(self, a):
        """The step in the compiled batch; None (nothing done) when the task cannot take it."""
        rows = self._cls.batch_rows(self._tasks, self._physics, a)     # checks every action first
        if rows is None:
            return None
        batch, out, refs, keys = self._compiled
        rows = np.ascontiguousarray(rows, dtype=float)
        if keys is None:
            whys = batch.run(self._n_sub, self.threads, rows)
        else:
            whys = batch.run(self._n_sub, self.threads, rows, out, refs, OBSERVE_PARAMS)
        self._rows = rows
        if whys.any():
            self._fail(whys)
        self._count += 1
        if keys is None:      # per copy, up to date, in dm_control's order: after_step, reward, end, obs
            self._sync()
            self._each(range(self.n), lambda e, k: None)
            reward = self._cls.batch_reward(self._tasks, self._physics)
            step_type, discount = self._ends()
            return BatchStep(step_type, reward, discount, self._observe())
        step_type, discount = self._ends()
        obs, reward = observe.split(out, keys)
        return BatchStep(step_type, reward, discount, self._flatten(obs))

    def _fail(self, whys):
        """A copy failed in the compiled batch: every copy's bookkeeping brought up to date, the first
        failed copy's error raised naming it (as ``compiled_done`` raises it: a PhysicsError for a
        diverged copy)."""
        self._sync()
        i = int(np.flatnonzero(whys)[0])
        ph = self._physics[i]
        self._each([i], lambda e, k: ph.compiled_done(ph.compiled_loop(), int(whys[i])))
        raise AssertionError(f"unreachable: copy {i} failed with {int(whys[i])} but raised nothing")

    def _ends(self, stepped=slice(None)):
        """(step_type, discount) of the ``stepped`` copies after their step counts moved: LAST at the
        step limit or at the task's termination (asked per copy, when the task defines one)."""
        idx = np.arange(self.n)[stepped]
        ended = self._count[idx] >= self._limit[idx]
        discount = np.ones(idx.size)
        if self._cls.get_termination is not _NO_TERMINATION:
            self._sync()
            for k, i in enumerate(idx):
                if not ended[k]:
                    d = self._tasks[i].get_termination(self._physics[i])
                    if d is not None:
                        ended[k], discount[k] = True, d
        self._last[idx] = ended
        return np.where(ended, LAST, MID), discount

    # -- copy by copy -----------------------------------------------------------------------
    def _step_copies(self, a):
        self._sync()
        resetting = [i for i in range(self.n) if self._last[i]]
        stepping = [i for i in range(self.n) if not self._last[i]]
        if stepping:
            self._cls.batch_before_step([self._tasks[i] for i in stepping],
                                        [self._physics[i] for i in stepping], a[stepping])
        self._run(stepping)
        step_type = np.full(self.n, MID)
        reward = np.zeros(self.n)
        discount = np.ones(self.n)
        if stepping:
            reward[stepping] = self._cls.batch_reward([self._tasks[i] for i in stepping],
                                                      [self._physics[i] for i in stepping])
            self._count[stepping] += 1
            step_type[stepping], discount[stepping] = self._ends(stepping)
        for i in resetting:
            self._reset_copy(i)
            step_type[i] = FIRST
        self._sync()
        return BatchStep(step_type, reward, discount, self._observe())

    def _run(self, stepping):
        idx = set(stepping)
        chunks = [[i for i in c if i in idx] for c in self._chunks]
        chunks = [c for c in chunks if c]
        if self._pool is None or len(chunks) < 2:
            for c in chunks:
                self._step_chunk(c)
            return
        futures = [self._pool.submit(self._step_chunk, c) for c in chunks[1:]]
        errors = []
        try:
            self._step_chunk(chunks[0])       # this thread steps one chunk itself
        except Exception as err:
            errors.append(err)
        for f in futures:                     # every thread done before anything is raised
            try:
                f.result()
            except Exception as err:
                errors.append(err)
        if errors:
            raise errors[0]

    def _each(self, copies, advance):
        """``advance(env, k)`` and ``after_step`` for the k-th of ``copies``; an error names the copy."""
        for k, i in enumerate(copies):
            e = self._envs[i]
            try:
                advance(e, k)
                e.task.after_step(e.physics)
            except control.PhysicsError as err:
                raise control.PhysicsError(f"BatchEnv copy {i}: {err}") from err
            except Exception as err:
                err.add_note(f"BatchEnv: copy {i}")
                raise

    def _step_chunk(self, copies):
        """A chunk's physics steps: one foreign call for compiled copies, else each copy's step."""
        loops = [self._envs[i].physics.compiled_loop() for i in copies]
        if loops and all(lp is not None for lp in loops):
            whys = cl.run_batch(loops, self._n_sub)
            self._each(copies, lambda e, k: e.physics.compiled_done(loops[k], whys[k]))
        else:
            self._each(copies, lambda e, k: e.physics.step(e._n_sub_steps))

    def _observe(self):
        return self._flatten(self._cls.batch_observation(self._tasks, self._physics))

    def _flatten(self, obs):
        if self._flat:
            flat = np.concatenate([np.asarray(v, dtype=float).reshape(self.n, -1) for v in obs.values()],
                                  axis=1)
            return collections.OrderedDict([(control.FLAT_OBSERVATION_KEY, flat)])
        return obs

    @exclusive
    def close(self):
        self._sync()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
