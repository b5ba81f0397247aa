"""Progress of the long phases of a run: collecting samples, fitting, evaluating, SB3's training steps.

On a terminal each phase is a tqdm bar. Anywhere else (a file, a pipe, a CI log) a bar's redraws
arrive as one line cut at the log's width, so a phase writes plain lines instead: one at most every
:data:`PLAIN_INTERVAL` seconds, one per update where each update is worth a line (a fitting
iteration), and one when the phase ends. Progress goes to stderr, as tqdm's does, so stdout keeps
only results; :func:`write` prints a result line without breaking a bar.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

from stable_baselines3.common.callbacks import BaseCallback
from tqdm.std import tqdm

__all__ = ["PLAIN_INTERVAL", "AnnounceEvaluations", "EvaluationProgress", "Progress", "StepProgress", "write"]

PLAIN_INTERVAL = 5.0  # s between two plain lines of one phase: a line every few seconds reads as progress in a log


def is_terminal(stream: Any) -> bool:
    """Whether ``stream`` is a terminal, where a bar can redraw itself."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed file
        return False


class Progress:
    """One phase of work, ``done`` of ``total`` ``unit``, with a short ``note`` (e.g. the weight change).

    :param desc: what the phase does, the start of every line ("fitting").
    :param total: the count at which it is done (None: unknown).
    :param unit: what is counted ("iterations", "episodes", "steps").
    :param every_update: off a terminal, a line per :meth:`update` rather than one per interval.
    :param stream: where to show it (default: ``sys.stderr``).
    """

    _open = 0  # phases showing now: a phase inside another (an evaluation while training) is not kept

    def __init__(self, desc: str, total: int | None, unit: str, every_update: bool = False,
                 stream: TextIO | None = None) -> None:
        self.desc, self.total, self.unit, self.every_update = desc, total, unit, every_update
        self.stream = sys.stderr if stream is None else stream
        self.done, self.note = 0, ""
        self.start = self._last = time.monotonic()
        self._shown: tuple[int, str] | None = None
        self._closed = False
        self.bar = None
        if is_terminal(self.stream):
            self.bar = tqdm(total=total, desc=desc, unit=f" {unit}", file=self.stream, dynamic_ncols=True,
                            leave=Progress._open == 0)
        Progress._open += 1

    def update(self, done: int, note: str = "") -> None:
        """``done`` of the total so far, with the note to show beside it."""
        self.done, self.note = done, note
        if self.bar is not None:
            if note:
                self.bar.set_postfix_str(note, refresh=False)
            self.bar.update(done - self.bar.n)
            return
        now = time.monotonic()
        if self.every_update or now - self._last >= PLAIN_INTERVAL:
            self._line(now)

    def advance(self, n: int) -> None:
        """``n`` more done."""
        self.update(self.done + n, self.note)

    def close(self) -> None:
        """End the phase: the bar's last state, or a last plain line unless the last one said the same."""
        if self._closed:
            return
        self._closed = True
        Progress._open -= 1
        if self.bar is not None:
            self.bar.close()
        elif self._shown != (self.done, self.note):
            self._line(time.monotonic())

    def _line(self, now: float) -> None:
        count = f"{self.done:,}" + ("" if self.total is None else f"/{self.total:,}")
        note = f", {self.note}" if self.note else ""
        print(f"{self.desc}: {count} {self.unit}{note} ({now - self.start:.1f} s)", file=self.stream, flush=True)
        self._last, self._shown = now, (self.done, self.note)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def write(text: str, stream: TextIO | None = None) -> None:
    """Print a line (default: to stdout) above any bar that is showing, which then redraws."""
    tqdm.write(text, file=sys.stdout if stream is None else stream)


class EvaluationProgress:
    """The ``progress`` hook of :func:`~sb3_adelta.evaluation.episodes.evaluate_episodes`, shown as one
    :class:`Progress` per evaluation: steps of the horizon, and how many episodes are done."""

    def __init__(self, desc: str = "evaluating", stream: TextIO | None = None) -> None:
        self.desc, self.stream = desc, stream
        self.phase: Progress | None = None

    def __call__(self, steps: int, horizon: int, done: int, episodes: int) -> None:
        if self.phase is not None and steps <= self.phase.done:  # a new evaluation after one that raised
            self.phase.close()
            self.phase = None
        if self.phase is None:  # the first step of an evaluation
            self.phase = Progress(self.desc, horizon, "steps", stream=self.stream)
        self.phase.update(steps, f"{done}/{episodes} episodes done")
        if steps >= horizon or done >= episodes:  # every evaluation ends one of these two ways
            self.phase.close()
            self.phase = None


class StepProgress(BaseCallback):
    """The env steps of one SB3 ``learn`` as a :class:`Progress` (SB3's ``progress_bar=True`` draws a
    rich bar, which off a terminal is one cut line)."""

    def __init__(self, desc: str = "training", stream: TextIO | None = None) -> None:
        super().__init__()
        self.desc, self.stream = desc, stream
        self.progress: Progress | None = None
        self._start = 0

    def _on_training_start(self) -> None:
        self._start = self.model.num_timesteps
        # learn()'s total_timesteps is the count to reach: SB3 adds the earlier count when it continues one
        self.progress = Progress(self.desc, self.locals["total_timesteps"] - self._start, "steps", stream=self.stream)

    def _on_step(self) -> bool:
        if self.progress is not None:
            self.progress.update(self.model.num_timesteps - self._start)
        return True

    def _on_training_end(self) -> None:
        if self.progress is not None:
            self.progress.close()


class AnnounceEvaluations(BaseCallback):
    """Tells ``on_evaluation(step, summary, at_end)`` of each evaluation that ``metrics`` (an
    ``EpisodeMetricsCallback`` before this one in the callback list) makes while training, as it is
    made (``at_end`` False), and of the last one, the run's result, when training ends (True): that
    may be one told already, made on the last step."""

    def __init__(self, metrics: Any, on_evaluation: Callable[[int, Any, bool], Any]) -> None:
        super().__init__()
        self.metrics, self.on_evaluation, self.told = metrics, on_evaluation, 0

    def _on_step(self) -> bool:
        for step, summary in self.metrics.evaluations[self.told:]:
            self.on_evaluation(step, summary, False)
        self.told = len(self.metrics.evaluations)
        return True

    def _on_training_end(self) -> None:
        if self.metrics.evaluations:
            self.on_evaluation(*self.metrics.evaluations[-1], True)
