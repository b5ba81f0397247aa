"""Can the adaptive-delta front end carry a controller that already works? A slope-overload check for any task.

Trains the static grid's shipped entry (``DiscretizeAction(5)`` + DQN, ``hyperparams/dqn_discretize.yml``) on a
gymnasium id, or loads a model saved from it, then tests on the same 20 starts:

- the grid policy on the plant itself;
- the same policy delta-modulated through the front end's shipped settings (``hyperparams/dqn.yml``'s
  ``env_wrapper``): each step, increase every variable whose target is above A (``DeltaTrackingPolicy``).

A tracked return far below the grid's own says that the plant needs faster action changes than Δ's doubling
gives at the env's control period (slope overload), before any learning. Used in docs/suite.md::

    python examples/track_policy.py InvertedDoublePendulum-v5
    python examples/track_policy.py InvertedDoublePendulum-v5 --wrapper '{"magnitudes": [1, 4]}'
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym

from sb3_adelta import zoo
from sb3_adelta.evaluation.episodes import acting, evaluate_episodes
from sb3_adelta.learners.tracking import DeltaTrackingPolicy, discretize_action_map


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("env", help="a gymnasium id with entries in dqn.yml and dqn_discretize.yml")
    parser.add_argument("--model", help="a DQN saved from the grid's entry (default: train it now)")
    parser.add_argument("--seed", type=int, default=0, help="the grid learner's seed")
    parser.add_argument("--wrapper", default="{}", help="front-end settings over the shipped entry's (JSON)")
    args = parser.parse_args()

    grid_hp = zoo.resolve("dqn", args.env, "hyperparams/dqn_discretize.yml")
    ad_hp = zoo.resolve("dqn", args.env)
    (name, settings), = ad_hp["env_wrapper"][0].items()
    ad_wrapper = [{name: {**settings, **json.loads(args.wrapper)}}]
    if args.model:
        from stable_baselines3 import DQN

        grid = DQN.load(args.model)
    else:
        grid, steps, _ = zoo.make_model("dqn", args.env, grid_hp, args.seed)
        started = time.process_time()
        grid.learn(steps)
        print(f"trained the grid's DQN for {steps} steps in {time.process_time() - started:.0f} CPU s")

    to_action = discretize_action_map(zoo.make_checked_env(args.env, {}, grid_hp.get("env_wrapper")))
    for label, policy, wrapper in (
            ("DiscretizeAction(5) + DQN on the plant", acting(grid), grid_hp.get("env_wrapper")),
            (f"the same, delta-modulated ({ad_wrapper[0][name]})", None, ad_wrapper)):
        env = zoo.make_vec(args.env, 20, {}, wrapper)
        if policy is None:
            policy = DeltaTrackingPolicy(grid, _front_end(env), to_action)
        s = evaluate_episodes(policy, env, seed=1000).summary()
        print(f"{label}: return {s['episode_return']:.1f} ± {s['episode_return_ci']:.1f}, "
              f"TV per step {s['normalized_tv']:.3f}, mean |a| {s['normalized_effort']:.3f}, "
              f"{s['balancing_steps']:.1f} steps")


def _front_end(env: gym.vector.VectorEnv) -> object:
    """The front end of the first sub-env of a vector env of wrapped envs."""
    sub = env.envs[0]
    while not hasattr(sub, "front_end"):
        sub = sub.env
    return sub.front_end


if __name__ == "__main__":
    main()
