"""A progress bar over simulated time, silent unless asked (used by ``Simulation.run`` and
``dem.run.run_scene``).

The bar never runs past its total: a time beyond it (the settling phase after the loading
programme) is clamped, so tqdm neither warns ("clamping frac") nor shows a negative time left;
:meth:`Progress.extend` moves the total on (run_scene does so when settling starts)."""
from __future__ import annotations


class Progress:
    """A tqdm bar over simulated time (silent unless asked)."""

    def __init__(self, enabled, total):
        self.bar = None
        self.total = max(float(total), 0.0)
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="s(sim)", unit_scale=True, leave=False,
                            bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}] {postfix}")
        self.last = 0.0

    def update(self, t):
        """Move the bar to simulated time ``t`` (clamped to ``[last, total]``)."""
        t = min(max(float(t), self.last), self.total)
        if self.bar is not None and t > self.last:
            self.bar.update(t - self.last)
        self.last = t

    def extend(self, total):
        """Raise the total to ``total`` (e.g. the end of the settling window); never lowers it."""
        total = float(total)
        if total > self.total:
            self.total = total
            if self.bar is not None:
                self.bar.total = total
                self.bar.refresh()

    def note(self, text):
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def close(self):
        if self.bar is not None:
            self.bar.close()
