"""A Gymnasium training-loop stub: the ``station_keeping`` task through ``urvm_mj.env.gym.make``
(shimmy around the dm_env task; ``pip install "urvm-mj[gym]"``), episodes of a random policy,
with the return per episode. Put your agent where the policy is.

    python examples/gym_random_policy.py [--duration SECONDS] [--episodes N] [--seed S]
"""
import argparse

import numpy as np

from urvm_mj.env.gym import make


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="episode length in simulated seconds")
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    env = make("station_keeping", environment_kwargs={"time_limit": args.duration})
    env.action_space.seed(args.seed)
    policy = lambda obs: env.action_space.sample()      # noqa: E731  (your agent here)
    try:
        for episode in range(args.episodes):
            obs, info = env.reset(seed=args.seed + episode)
            ret, steps, done = 0.0, 0, False
            while not done:
                obs, reward, terminated, truncated, info = env.step(policy(obs))
                ret += float(reward)
                steps += 1
                done = terminated or truncated
            assert np.isfinite(ret) and 0.0 <= ret <= steps      # rewards are in [0, 1]
            print(f"episode {episode}: {steps} steps, return {ret:.3f} "
                  f"({'terminated' if terminated else 'time limit'})")
    finally:
        env.close()


if __name__ == "__main__":
    main()
