"""One progress bar over the control steps of one or many runs (tqdm on stderr)."""

from __future__ import annotations

from typing import Callable


class StepProgress:
    """A bar of ``total`` control steps; ``runner(label)`` gives a run's progress callback.

    ``enabled=False`` draws nothing (callbacks are ``None``).  ``advance(n)`` adds steps
    counted elsewhere (e.g. by worker processes).
    """

    def __init__(self, total: int, enabled: bool, desc: str = "cdpr") -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", desc=desc, dynamic_ncols=True)

    @property
    def enabled(self) -> bool:
        return self.bar is not None

    def label(self, text: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def advance(self, steps: int) -> None:
        if self.bar is not None and steps:
            self.bar.update(steps)

    def runner(self, label: str) -> Callable[[int, int], None] | None:
        """A ``progress(k, total)`` callback for one run (``k`` steps done of ``total``)."""
        if self.bar is None:
            return None
        self.label(label)
        return step_counter(self.advance)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def step_counter(report: Callable[[int], None], every: int = 50) -> Callable[[int, int], None]:
    """A ``progress(k, total)`` callback that reports the steps done since its last report."""
    last = [0]

    def cb(k: int, total: int) -> None:
        if k - last[0] >= every or k == total:
            report(k - last[0])
            last[0] = k

    return cb
