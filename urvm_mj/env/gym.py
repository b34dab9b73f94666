"""Optional Gymnasium adapter (``pip install urvm-mj[gym]``: shimmy >= 2.0, gymnasium >= 1.0).

    from urvm_mj.env.gym import make
    g = make("station_keeping", environment_kwargs={"time_limit": 2.0})
    obs, info = g.reset(seed=0)              # seeds the task's RandomState
    obs, reward, terminated, truncated, info = g.step(g.action_space.sample())
    g.close()

Observations are a ``gymnasium.spaces.Dict`` of the dm_env observation arrays; the episode ends
with ``truncated=True`` at the time limit (dm_env's LAST with discount 1).

    from urvm_mj.env.gym import make_vec
    v = make_vec("station_keeping", 8, threads=2)    # a gymnasium.vector.VectorEnv (next-step autoreset)
    obs, info = v.reset(seed=0)                      # copy i seeded with 0 + i
    obs, rewards, terminations, truncations, info = v.step(v.action_space.sample())

The vector env is its ``BatchEnv``'s: one thread at a time (``ConcurrentUse`` otherwise), and
``copy.deepcopy`` / pickle give an independent vector env (its BatchEnv copied, its spaces and
random generator too) whether or not it has stepped.
"""
import numpy as np

from ..plant.threads import OneThread, exclusive
from .batch_env import LAST, BatchEnv
from .suite import load


def make(task_name, *, task_kwargs=None, environment_kwargs=None, render_mode=None, render_kwargs=None):
    """``shimmy.DmControlCompatibilityV0`` around ``urvm_mj.env.load(task_name, ...)``."""
    try:
        from shimmy import DmControlCompatibilityV0
    except ImportError as e:
        raise ImportError("urvm_mj.env.gym needs shimmy and gymnasium: pip install 'urvm-mj[gym]' "
                          f"(or pip install 'shimmy>=2.0' 'gymnasium>=1.0'); {e}") from e
    return DmControlCompatibilityV0(load(task_name, task_kwargs=task_kwargs,
                                         environment_kwargs=environment_kwargs),
                                    render_mode=render_mode, render_kwargs=render_kwargs)


def make_vec(task_name, n, *, seeds=None, task_kwargs=None, environment_kwargs=None, threads=None):
    """A ``gymnasium.vector.VectorEnv`` of n copies of the task: ``urvm_mj.env.batch_env.BatchEnv``
    (the copies stepped across ``threads``, observations and rewards bit for bit those of single
    envs) behind Gymnasium 1.x's vector API. Autoreset: ``AutoresetMode.NEXT_STEP`` (declared in
    ``metadata["autoreset_mode"]``): the step after a copy's terminal step resets it, ignores its
    action and returns its first observation with reward 0, terminated = truncated = False.
    ``reset(seed=s)`` seeds copy i with s + i (a list: one seed per copy), as
    ``make(task_name).reset(seed=s + i)`` seeds a single env; terminations are dm_env LASTs with
    discount 0, truncations those with discount > 0 (the time limit). ``reset(seed=None)`` leaves the
    copies' random states as they are (gymnasium's None); ``options`` are not supported (None or {})."""
    cls = _vector_env_class()
    return cls(BatchEnv(task_name, n, seeds=seeds, task_kwargs=task_kwargs,
                        environment_kwargs=environment_kwargs, threads=threads))


_VECTOR = {}


def _new_vector_env():
    """An empty URVMVectorEnv for unpickling and copying (its state follows: ``__reduce__``)."""
    cls = _vector_env_class()
    return cls.__new__(cls)


def _vector_env_class():
    if "cls" in _VECTOR:
        return _VECTOR["cls"]
    try:
        from gymnasium.vector import AutoresetMode, VectorEnv
        from gymnasium.vector.utils import batch_space
        from shimmy.utils.dm_env import dm_spec2gym_space
    except ImportError as e:
        raise ImportError("urvm_mj.env.gym.make_vec needs shimmy and gymnasium >= 1.0: pip install "
                          f"'urvm-mj[gym]'; {e}") from e

    class URVMVectorEnv(VectorEnv):
        """Gymnasium vector env over a ``BatchEnv`` (see ``make_vec``)."""

        metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

        def __init__(self, batch):
            self._guard = OneThread("make_vec env (URVMVectorEnv)")
            self.batch = batch
            self.num_envs = batch.n
            self.single_observation_space = dm_spec2gym_space(batch.observation_spec())
            self.single_action_space = dm_spec2gym_space(batch.action_spec())
            self.observation_space = batch_space(self.single_observation_space, batch.n)
            self.action_space = batch_space(self.single_action_space, batch.n)

        @exclusive
        def reset(self, *, seed=None, options=None):
            """seed: None, an int (copy i gets seed + i) or one seed per copy (gymnasium's
            SyncVectorEnv convention); every seed is checked before any copy is reset."""
            if options:
                raise ValueError(f"make_vec env reset: options are not supported (every copy is reset); "
                                 f"got {options!r}")
            try:
                obs = self.batch.reset(seeds=seed)
            except ValueError as e:
                e.add_note(f"make_vec env reset: seed={seed!r} (None, one whole number: copy i gets "
                           f"seed + i, or one seed per copy)")
                raise
            if seed is None or isinstance(seed, (int, np.integer)):
                super().reset(seed=None if seed is None else int(seed))   # the vector env's own np_random
            return dict(obs), {}

        @exclusive
        def step(self, actions):
            st = self.batch.step(actions)
            last = st.step_type == LAST
            return (dict(st.observation), st.reward, last & (st.discount == 0), last & (st.discount > 0),
                    {"discount": st.discount, "step_type": st.step_type})

        def close_extras(self, **kwargs):
            self.batch.close()

        def __reduce__(self):
            # a class made at first use (gymnasium is optional): rebuilt by a module-level function
            return (_new_vector_env, (), self.__dict__)

    _VECTOR["cls"] = URVMVectorEnv
    return URVMVectorEnv
