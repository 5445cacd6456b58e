"""Triggers: when operations and recorders fire, and when a run stops.

A trigger is called with the simulation after each step and answers True or False.
They combine with ``&``, ``|`` and ``~``::

    sim.run(until=At(seconds=0.3) | When(lambda s: s.block.velocity[2] > 0))
"""

from __future__ import annotations

import math
import time as _time
from typing import Callable


class Trigger:
    """Base class: override :meth:`__call__`."""

    def __call__(self, sim) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def __and__(self, other: "Trigger") -> "Trigger":
        return _And(self, other)

    def __or__(self, other: "Trigger") -> "Trigger":
        return _Or(self, other)

    def __invert__(self) -> "Trigger":
        return _Not(self)

    def reset(self) -> None:
        """Forget any state (``At`` remembers that it fired, ``Every(seconds=)`` its next
        firing time)."""


class Every(Trigger):
    """Fires every ``steps`` steps, or each time another ``seconds`` [s] of simulated time
    has passed since ``start`` [s] (0 by default). ``Every()`` fires every step."""

    def __init__(self, steps: int | None = None, seconds: float | None = None,
                 start: float = 0.0):
        if steps is not None and seconds is not None:
            raise ValueError("Every takes steps or seconds, not both")
        if steps is not None and steps < 1:
            raise ValueError(f"Every(steps=) must be >= 1, got {steps}")
        if seconds is not None and not seconds > 0:
            raise ValueError(f"Every(seconds=) must be > 0, got {seconds} [s]")
        if steps is not None and start:
            raise ValueError("Every(steps=) counts the simulation's steps; start is for seconds")
        self.steps = 1 if steps is None and seconds is None else steps
        self.seconds, self.start = seconds, float(start)
        self._next = None if seconds is None else self.start + seconds

    def __call__(self, sim) -> bool:
        if self.steps is not None:
            return sim.step % self.steps == 0
        if sim.time >= self._next - 1e-12 * self.seconds:
            self._next += self.seconds * max(1, math.floor((sim.time - self._next) / self.seconds) + 1)
            return True
        return False

    def reset(self) -> None:
        self._next = None if self.seconds is None else self.start + self.seconds

    def __repr__(self) -> str:
        if self.steps:
            return f"Every(steps={self.steps})"
        return f"Every(seconds={self.seconds}" + (f", start={self.start})" if self.start else ")")


class WallClock(Trigger):
    """Fires each time another ``seconds`` [s] of wall-clock time has passed since it was
    first asked (or last fired): for work saved against a crash, which must not depend on
    the simulated time. Pickled, it forgets its clock: read back, it counts from its next
    call."""

    def __init__(self, seconds: float):
        if not seconds > 0:
            raise ValueError(f"WallClock(seconds=) must be > 0, got {seconds:g} [s]")
        self.seconds = float(seconds)
        self._last = None

    def __call__(self, sim) -> bool:
        now = _time.perf_counter()
        if self._last is None:
            self._last = now
        elif now - self._last >= self.seconds:
            self._last = now
            return True
        return False

    def reset(self) -> None:
        self._last = None

    def __getstate__(self):
        return {**self.__dict__, "_last": None}  # another process's clock means nothing

    def __repr__(self) -> str:
        return f"WallClock(seconds={self.seconds})"


class At(Trigger):
    """Fires once: at the first step where the time reaches ``seconds`` [s] (or the step
    count reaches ``step``). ``run(until=At(seconds=0.1))`` stops there; an operation on
    ``At`` is applied once."""

    def __init__(self, seconds: float | None = None, step: int | None = None):
        if (seconds is None) == (step is None):
            raise ValueError("At takes exactly one of seconds or step")
        self.seconds, self.at_step = seconds, step
        self._fired = False

    def __call__(self, sim) -> bool:
        if self._fired:
            return False
        if self.at_step is not None:
            reached = sim.step >= self.at_step
        else:
            # half a step of tolerance: At(seconds=n*dt) fires at step n, not n + 1
            reached = sim.time >= self.seconds - 0.5 * sim.dt
        self._fired = reached
        return reached

    def reset(self) -> None:
        self._fired = False

    def __repr__(self) -> str:
        return f"At(seconds={self.seconds})" if self.at_step is None else f"At(step={self.at_step})"


class When(Trigger):
    """Fires when ``predicate(sim)`` is true."""

    def __init__(self, predicate: Callable[[object], bool]):
        self.predicate = predicate

    def __call__(self, sim) -> bool:
        return bool(self.predicate(sim))

    def __repr__(self) -> str:
        return f"When({getattr(self.predicate, '__name__', 'predicate')})"


class _And(Trigger):
    def __init__(self, a, b):
        self.a, self.b = a, b

    def __call__(self, sim):
        # evaluate both: Every(seconds=) keeps its schedule only if it is asked each step
        a, b = self.a(sim), self.b(sim)
        return a and b

    def reset(self):
        self.a.reset(), self.b.reset()

    def __repr__(self):
        return f"({self.a!r} & {self.b!r})"


class _Or(_And):
    def __call__(self, sim):
        a, b = self.a(sim), self.b(sim)
        return a or b

    def __repr__(self):
        return f"({self.a!r} | {self.b!r})"


class _Not(Trigger):
    def __init__(self, a):
        self.a = a

    def __call__(self, sim):
        return not self.a(sim)

    def reset(self):
        self.a.reset()

    def __repr__(self):
        return f"~{self.a!r}"
