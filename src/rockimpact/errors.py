"""Errors and the checks that raise them: every message names the quantity, value and unit."""

from __future__ import annotations

import numpy as np


class RockImpactError(Exception):
    """Base of rockimpact's own errors."""


class ParameterError(RockImpactError, ValueError):
    """A parameter outside its physical range."""


class TimeStepError(ParameterError):
    """A time step above the critical one."""


class ConvergenceError(RockImpactError, ArithmeticError):
    """An implicit update that did not converge; the message names the step and the state."""


class UnstableRunError(RockImpactError, ArithmeticError):
    """A run that went unstable; the message names the step, the component and the
    quantity (its result is not written)."""


class NonFiniteError(UnstableRunError, FloatingPointError):
    """A run produced a NaN or an infinity; the message names the step, the body and the
    quantity."""


class EnergyGrowthError(UnstableRunError):
    """A run whose energy ledger gained more than its guard allows
    (:class:`~rockimpact.measure.guard.EnergyGuard`): finite, but unstable."""


def check_positive(name: str, value, unit: str) -> None:
    """Raise :class:`ParameterError` unless every entry of ``value`` is finite and > 0."""
    arr = np.asarray(value, dtype=float)
    bad = ~(np.isfinite(arr) & (arr > 0))
    if bad.any():
        shown = arr if arr.ndim == 0 else arr[bad].flat[0]
        where = "" if arr.ndim == 0 else f" (entry {int(np.flatnonzero(bad)[0])})"
        raise ParameterError(f"{name} must be positive and finite, got {float(shown):g} [{unit}]{where}")


def check_nonnegative(name: str, value, unit: str) -> None:
    """Raise :class:`ParameterError` unless ``value`` is finite and >= 0."""
    v = float(value)
    if not (np.isfinite(v) and v >= 0):
        raise ParameterError(f"{name} must be non-negative and finite, got {v:g} [{unit}]")


def check_fraction(name: str, value, of: str) -> None:
    """Raise :class:`ParameterError` unless 0 < ``value`` <= 1 (NaN refused): a fraction
    ``of`` something, in words (e.g. "the critical time step") [-]."""
    v = float(value)
    if not 0.0 < v <= 1.0:
        raise ParameterError(f"{name} must lie in (0, 1] (a fraction of {of}), got {v:g} [-]")


def check_range(name: str, value, lo: float, hi: float, unit: str, closed: bool = True) -> None:
    """Raise :class:`ParameterError` unless lo <= value <= hi (or lo < value < hi)."""
    v = float(value)
    ok = (lo <= v <= hi) if closed else (lo < v < hi)
    if not (np.isfinite(v) and ok):
        brackets = "[{}, {}]" if closed else "({}, {})"
        raise ParameterError(f"{name} must lie in {brackets.format(lo, hi)}, got {v:g} [{unit}]")
