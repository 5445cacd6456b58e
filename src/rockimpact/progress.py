"""Progress of a long run: a tqdm bar on stderr, in simulated milliseconds when the run has
a time limit, in steps otherwise."""

from __future__ import annotations

from .triggers import At


def time_limit(trigger) -> float | None:
    """The earliest At(seconds=) that can end a run of ``trigger``, if any [s]."""
    if isinstance(trigger, At):
        return trigger.seconds
    limits = [time_limit(t) for t in (getattr(trigger, "a", None), getattr(trigger, "b", None))
              if t is not None]
    limits = [t for t in limits if t is not None]
    return min(limits) if limits else None


class ProgressBar:
    """The bar of one ``Simulation.run`` until ``until``."""

    def __init__(self, until, sim, desc: str = "DEM"):
        from tqdm import tqdm

        self.start = sim.time
        self.end = time_limit(until)
        if self.end is not None:
            self.bar = tqdm(total=round((self.end - sim.time) * 1e3, 3), unit="ms", desc=desc,
                            bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} ms [{elapsed}<{remaining}]")
        else:
            self.bar = tqdm(unit="step", desc=desc)
        self.step0 = sim.step

    def update(self, sim) -> None:
        if self.end is not None:
            self.bar.n = round(min(sim.time, self.end) - self.start, 6) * 1e3
        else:
            self.bar.n = sim.step - self.step0
        self.bar.refresh()

    def close(self, sim) -> None:
        """Stop the bar where the run stopped (a run that ends early fills it there)."""
        self.update(sim)
        if self.end is not None:
            self.bar.total = self.bar.n
        self.bar.refresh()
        self.bar.close()
