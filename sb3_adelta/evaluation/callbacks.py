"""An SB3 callback that evaluates with :func:`~sb3_adelta.evaluation.episodes.evaluate_episodes` and logs the
same tags for every algorithm, so one TensorBoard compares 3-action, adaptive-delta and continuous
agents, and compares them with any SB3 or rl_zoo3 run.

What SB3's ``EvalCallback`` logs has SB3's name: ``eval/mean_reward`` (the mean undiscounted episode
return, the summary's ``episode_return``), ``eval/mean_ep_length`` (``balancing_steps``: an episode
ends when the plant fails or at the horizon) and ``eval/success_rate`` (``success``). SB3 takes
success from the last ``info["is_success"]`` of an episode and logs it only for envs that report one;
here it is the summary's success fraction, logged on every env: the bicycle reached the goal (its
``info["is_success"]`` at the end), the pendulum balanced for the whole horizon (it reports no
``is_success``). The rest keep their summary names: ``eval/crashed`` (the crash fraction),
``eval/discounted_return``, ``eval/mean_abs_action``, ``eval/action_tv_per_second``,
``eval/switch_rate``, ``eval/caps_smoothness``, on the action normalised to [−1, 1] ``eval/normalized_tv``
(total variation per step), ``eval/normalized_effort`` (mean |action|) and ``eval/caps_sm`` (CAPS's spectral
smoothness), the bias of the controller (``eval/mean_action``,
signed, and ``eval/mean_angle``, the signed mean angle of the plant: its lean), plus
``eval/steps_to_goal`` and ``eval/closest_distance`` on the bicycle, ``eval/up_fraction`` on the pendulum
array (the fraction of its pendulums up at the end; ``eval/mean_abs_action`` is there the mean over
pendulums), and the histograms
``eval/action_values`` (the first action variable) and ``eval/delta`` (log2 Δ, adaptive-delta envs
only). The action metrics are in physical units on our ids, one tag per variable on the bicycle
(``eval/mean_abs_action_tau`` in N·m, ``eval/mean_abs_action_d`` in m).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from sb3_adelta.envs.checks import is_int
from sb3_adelta.evaluation.episodes import EpisodeResults, Summary, acting, evaluate_episodes

# SB3's EvalCallback names, for the summary's metrics that are SB3's concepts
SB3_NAMES = {"episode_return": "mean_reward", "balancing_steps": "mean_ep_length", "success": "success_rate"}
# The summary's metrics logged as eval/* (a per-variable metric once per action variable), in this order
LOGGED = ("episode_return", "balancing_steps", "success", "crashed", "discounted_return", "mean_abs_action",
          "mean_action", "mean_angle", "action_tv_per_second", "switch_rate", "caps_smoothness", "normalized_tv",
          "normalized_effort", "caps_sm", "steps_to_goal", "closest_distance", "up_fraction")


class EpisodeMetricsCallback(BaseCallback):
    """Every ``eval_freq`` calls of ``on_step`` (and at the end of training), run ``num_envs``
    evaluation episodes on ``eval_env`` (a vector env) and record the metrics; every evaluation's
    summary is kept in :attr:`evaluations` as ``(num_timesteps, summary)``, and :attr:`training_seconds` holds,
    for each, the wall seconds of training until then (from the start of training, the evaluations left out);
    :attr:`evaluation_seconds` is the wall time the evaluations took in all.

    :param eval_env: a vector env, e.g. ``gym.make_vec(id, num_envs=20)``; its rows are the episodes.
    :param eval_freq: evaluate every this many callback steps (SB3 algorithms: env steps;
        LSPI/FQI: fitting iterations); None: only at the end of training.
    :param horizon: steps per evaluation episode (default: the env's limit).
    :param seed: seed of the evaluation resets (fixed, so evaluations compare).
    :param progress: ``evaluate_episodes``'s progress hook, for every evaluation.
    """

    def __init__(
        self,
        eval_env: gym.vector.VectorEnv,
        eval_freq: int = 10_000,
        horizon: int | None = None,
        seed: int | None = 0,
        verbose: int = 0,
        progress: Callable[[int, int, int, int], Any] | None = None,
    ) -> None:
        super().__init__(verbose)
        if not isinstance(eval_env, gym.vector.VectorEnv):
            raise TypeError(f"eval_env must be a gymnasium VectorEnv (gym.make_vec(...)), got {type(eval_env)}")
        if eval_freq is not None and (not is_int(eval_freq) or eval_freq < 1):
            raise ValueError(f"eval_freq must be an integer >= 1 or None (at the end only), got {eval_freq!r}")
        self.eval_env, self.eval_freq, self.horizon, self.seed = eval_env, eval_freq, horizon, seed
        self.progress = progress
        self.last_results: EpisodeResults | None = None
        self.evaluations: list[tuple[int, Summary]] = []
        self.training_seconds: list[float] = []
        self._evaluated_at = -1
        self._started, self.evaluation_seconds = time.perf_counter(), 0.0

    def _on_training_start(self) -> None:
        self._started, self.evaluation_seconds = time.perf_counter(), 0.0

    def _on_step(self) -> bool:
        if self.eval_freq is not None and self.n_calls % self.eval_freq == 0:
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self._evaluated_at != self.n_calls:
            self.evaluate()

    def evaluate(self) -> Summary:
        """Run the evaluation now, record it and return the summary."""
        began = time.perf_counter()
        self.training_seconds.append(began - self._started - self.evaluation_seconds)
        # a model that trains behind VecNormalize sees the eval env through the training statistics of now
        results = evaluate_episodes(acting(self.model), self.eval_env, seed=self.seed, horizon=self.horizon,
                                    progress=self.progress)
        self.last_results, self._evaluated_at = results, self.n_calls
        summary = results.summary()
        for metric in LOGGED:
            for key in results.action_variables.keys(metric):
                if key in summary and np.isfinite(summary[key]):
                    self.logger.record(f"eval/{SB3_NAMES.get(key, key)}", summary[key])
        self.logger.record("eval/action_values", _samples(results.action_histogram, results.action_bin_edges))
        if results.delta_histogram is not None:
            self.logger.record("eval/delta", _samples(results.delta_histogram, None))
        self.logger.dump(step=self.num_timesteps)
        self.evaluations.append((int(self.num_timesteps), summary))
        self.evaluation_seconds += time.perf_counter() - began
        if self.verbose:
            print(f"eval at {self.num_timesteps}: success {summary['success']:.2f}, "
                  f"mean |action| {results.action_variables.describe(summary)}")
        return summary


def _samples(histogram: np.ndarray, edges: np.ndarray | None, cap: int = 100_000) -> np.ndarray:
    """Representative values of a count histogram (bin centres repeated), for TensorBoard's
    histogram of the first action variable (or log2 Δ); capped in size by proportional rounding."""
    counts = histogram.sum(axis=0)[0]  # over episodes, first variable
    centres = np.arange(len(counts), dtype=np.float64) if edges is None else (edges[0, 1:] + edges[0, :-1]) / 2
    total = counts.sum()
    if total > cap:
        counts = np.round(counts * (cap / total)).astype(np.int64)
    return np.repeat(centres, counts)
