"""The ``sb3-adelta`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from typing import Any

import gymnasium as gym
import yaml

from .evaluation import evaluate_episodes
from .policies import DeltaPDPolicy
from .registration import ENV_IDS


def load_hyperparams(algo: str, env_id: str) -> dict[str, Any]:
    """The entry for ``env_id`` in the shipped ``hyperparams/<algo>.yml`` (rl-zoo format)."""
    text = resources.files("sb3_adelta.hyperparams").joinpath(f"{algo}.yml").read_text()
    table = yaml.safe_load(text)
    if env_id not in table:
        raise SystemExit(f"hyperparams/{algo}.yml has no entry for {env_id!r}; it has: {', '.join(table)}")
    return dict(table[env_id])


def parse_kv(pairs: list[str], option: str) -> dict[str, Any]:
    """``k:v`` pairs with YAML-parsed values (numbers, booleans, lists; never evaluated as code)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition(":")
        if not sep or not key:
            raise SystemExit(f"{option} expects key:value pairs, got {pair!r}")
        out[key] = yaml.safe_load(value)
    return out


def cmd_demo(args: argparse.Namespace) -> int:
    """Run the delta-modulated PD rule and print balancing steps and mean |F|."""
    hp = load_hyperparams("pd", args.env)
    env_kwargs = {**hp.get("env_kwargs", {}), **parse_kv(args.env_kwargs, "--env-kwargs")}
    n = args.n_episodes if args.n_episodes is not None else int(hp.get("n_eval_episodes", 10))
    policy = DeltaPDPolicy(kp=hp["kp"] if args.kp is None else args.kp, kd=hp["kd"] if args.kd is None else args.kd)
    env = gym.make_vec(args.env, num_envs=n, vectorization_mode="vector_entry_point", **env_kwargs)
    results = evaluate_episodes(policy, env, seed=args.seed, horizon=args.horizon)
    summary = results.summary()
    print(f"{args.env} {env_kwargs}, PD rule kp={policy.kp} kd={policy.kd}, {n} episodes, seed {args.seed}")
    print(f"  success rate     {summary['success_rate']:.0%}")
    print(f"  balancing steps  mean {summary['balancing_steps']:.0f}, min {results.balancing_steps.min()}")
    print(f"  mean |F|         {summary['mean_abs_action']:.4f} N")
    if args.json:
        print(json.dumps(summary))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sb3-adelta", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="balance the pendulum with the delta-modulated PD rule (no learning)")
    demo.add_argument("--env", default="AdaptiveDeltaPendulum-v0", choices=[e for e in ENV_IDS if "AdaptiveDelta" in e])
    demo.add_argument("-n", "--n-episodes", type=int, default=None, help="episodes, run side by side")
    demo.add_argument("--horizon", type=int, default=None, help="steps per episode (default: the env's 15000)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--kp", type=float, default=None)
    demo.add_argument("--kd", type=float, default=None)
    demo.add_argument("--env-kwargs", nargs="*", default=[], metavar="k:v", help="e.g. max_force:100 noise:20")
    demo.add_argument("--json", action="store_true", help="also print the summary as JSON")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:  # bad kwargs reach us as ValueError naming the parameter
        print(f"sb3-adelta: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
