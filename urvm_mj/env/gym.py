"""Optional Gymnasium adapter (``pip install urvm-mj[gym]``: shimmy >= 2.0, gymnasium >= 1.0).

    from urvm_mj.env.gym import make
    g = make("station_keeping", environment_kwargs={"time_limit": 2.0})
    obs, info = g.reset(seed=0)              # seeds the task's RandomState
    obs, reward, terminated, truncated, info = g.step(g.action_space.sample())
    g.close()

Observations are a ``gymnasium.spaces.Dict`` of the dm_env observation arrays; the episode ends
with ``truncated=True`` at the time limit (dm_env's LAST with discount 1).
"""


def make(task_name, *, task_kwargs=None, environment_kwargs=None, render_mode=None, render_kwargs=None):
    """``shimmy.DmControlCompatibilityV0`` around ``urvm_mj.env.load(task_name, ...)``."""
    try:
        from shimmy import DmControlCompatibilityV0
    except ImportError as e:
        raise ImportError("urvm_mj.env.gym needs shimmy and gymnasium: pip install 'urvm-mj[gym]' "
                          f"(or pip install 'shimmy>=2.0' 'gymnasium>=1.0'); {e}") from e
    from . import load
    return DmControlCompatibilityV0(load(task_name, task_kwargs=task_kwargs,
                                         environment_kwargs=environment_kwargs),
                                    render_mode=render_mode, render_kwargs=render_kwargs)
