"""A progress bar over simulated time, silent unless asked (used by ``Simulation.run`` and
``dem.run.run_scene``)."""
from __future__ import annotations


class Progress:
    """A tqdm bar over simulated time (silent unless asked)."""

    def __init__(self, enabled, total):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="s(sim)", unit_scale=True, leave=False,
                            bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}] {postfix}")
        self.last = 0.0

    def update(self, t):
        if self.bar is not None:
            self.bar.update(t - self.last)
            self.last = t

    def note(self, text):
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def close(self):
        if self.bar is not None:
            self.bar.close()
