"""Density control: e_max and e_min by series of pluviations, relative density, and the
search for the deposition friction mu0 that reaches a target void ratio or Dr.

The source paper (Sect. 3.1) finds e_min and e_max of its DEM material by series of
pluviations varying the fall height and mu0 (low mu0 and a long fall: dense; high mu0 and
almost no fall: loose), then reaches Dr0 ~ 90 % (e0 = 0.538) by choosing mu0::

    Dr = (e_max - e) / (e_max - e_min)

The void ratio grows with mu0 (friction arrests the grains before they find the denser
arrangements), so the search brackets mu0 at a fixed fall height.

Both the bounds and the search run on a *specimen*: the same grains, law and fall in a box of
at most 8 x 8 x 6.5 of the largest grains (about 1,600 grains for the paper's), whose void ratio is
measured in a sphere away from its walls like the full stratum's. :func:`friction_for_dr`
finds mu0 there, and ``rockimpact stratum --dr`` then pluviates the full box once with it.
The bounds are cached beside the packings.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

from ..errors import ParameterError, check_range
from .pluviation import Pluviation, PluviationReport


def relative_density(e: float, e_min: float, e_max: float) -> float:
    """Dr = (e_max - e) / (e_max - e_min) [-]."""
    if not e_max > e_min:
        raise ParameterError(f"e_max ({e_max:g}) must exceed e_min ({e_min:g}) [-]")
    return (e_max - e) / (e_max - e_min)


@dataclass
class DensityBounds:
    """e_min and e_max of a material and the pluviations that gave them.

    Attributes
    ----------
    e_min, e_max : float
        Densest and loosest void ratios of the series [-].
    runs : list
        (mu0 [-], fall height [m], PluviationReport) of each pluviation.
    """

    e_min: float
    e_max: float
    runs: list = field(default_factory=list)

    def relative_density(self, e: float) -> float:
        return relative_density(e, self.e_min, self.e_max)

    def void_ratio(self, dr: float) -> float:
        """The void ratio of relative density ``dr`` [-]."""
        check_range("dr", dr, 0.0, 1.0, "-")
        return self.e_max - dr * (self.e_max - self.e_min)


def density_bounds(template: Pluviation, seed: int,
                   dense=((0.0, 0.5), (0.0, 0.1)), loose=((0.6, 0.02), (1.0, 0.02))) -> DensityBounds:
    """Pluviate ``template`` (its PSD, box and law) with each (mu0, fall height) of ``dense``
    and ``loose``; e_min and e_max are the extremes of the series."""
    runs = []
    for friction, fall in tuple(dense) + tuple(loose):
        _, report = replace(template, friction=friction, fall_height=fall).generate(seed)
        runs.append((friction, fall, report))
    e = [r.void_ratio for _, _, r in runs]
    return DensityBounds(min(e), max(e), runs)


@dataclass
class DensitySearch:
    """Result of :func:`find_friction`.

    Attributes: friction (the mu0 found) [-], packing, report, target_e [-], evaluations
    (list of (mu0, e)).
    """

    friction: float
    packing: object
    report: PluviationReport
    target_e: float
    evaluations: list


def find_friction(template: Pluviation, seed: int, target_e: float, tolerance: float = 0.01,
                  friction_max: float = 1.0, max_runs: int = 8) -> DensitySearch:
    """The mu0 whose pluviation of ``template`` gives ``target_e`` within ``tolerance``.

    Raises :class:`ParameterError` naming what could be reached when the target lies outside
    [e(mu0 = 0), e(mu0 = friction_max)] or the search does not converge in ``max_runs``.
    """
    evaluations = []

    def run(mu):
        packing, report = replace(template, friction=mu).generate(seed)
        evaluations.append((mu, report.void_ratio))
        return packing, report

    lo, hi = 0.0, float(friction_max)
    best = run(lo)
    if best[1].void_ratio > target_e + tolerance:
        raise ParameterError(f"target e = {target_e:g} is denser than the densest this "
                             f"pluviation reaches, e = {best[1].void_ratio:.4g} with mu0 = 0 [-]"
                             " (raise the fall height)")
    if abs(best[1].void_ratio - target_e) <= tolerance:
        return DensitySearch(lo, best[0], best[1], target_e, evaluations)
    top = run(hi)
    if top[1].void_ratio < target_e - tolerance:
        raise ParameterError(f"target e = {target_e:g} is looser than the loosest this "
                             f"pluviation reaches, e = {top[1].void_ratio:.4g} with "
                             f"mu0 = {hi:g} [-] (lower the fall height)")
    e_lo, e_hi = best[1].void_ratio, top[1].void_ratio
    for _ in range(max_runs - 2):
        # secant step inside the bracket, kept away from its ends
        t = (target_e - e_lo) / (e_hi - e_lo) if e_hi != e_lo else 0.5
        mu = lo + min(max(t, 0.1), 0.9) * (hi - lo)
        packing, report = run(mu)
        if abs(report.void_ratio - target_e) <= tolerance:
            return DensitySearch(mu, packing, report, target_e, evaluations)
        if report.void_ratio < target_e:
            lo, e_lo = mu, report.void_ratio
        else:
            hi, e_hi = mu, report.void_ratio
    raise ParameterError(f"no mu0 reached e = {target_e:g} +- {tolerance:g} in {max_runs} "
                         f"pluviations; tried (mu0, e): "
                         + ", ".join(f"({m:.3g}, {e:.4g})" for m, e in evaluations))


def specimen(template: Pluviation) -> Pluviation:
    """The small box of ``template``'s grains that the bounds and the mu0 search use:
    8 x 8 x 6.5 of the largest grains, or the template's own box where that is smaller [m]."""
    d = template.psd.d_max
    return replace(template, size=tuple(min(float(v), k * d)
                                        for v, k in zip(template.size, (8.0, 8.0, 6.5))))


def cached_bounds(template: Pluviation, seed: int) -> DensityBounds:
    """:func:`density_bounds` of ``template``'s :func:`specimen`, from the cache when there."""
    from ..io.packings import cached_json

    small = specimen(template)
    parameters = {"bounds_of": replace(small, friction=0.0, fall_height=0.0).parameters()}

    def measure():
        bounds = density_bounds(small, seed)
        return {"e_min": bounds.e_min, "e_max": bounds.e_max,
                "runs": [(mu, h, asdict(r)) for mu, h, r in bounds.runs]}

    data = cached_json("bounds", parameters, seed, measure)
    runs = [(mu, h, PluviationReport(**r)) for mu, h, r in data["runs"]]
    return DensityBounds(data["e_min"], data["e_max"], runs)


def friction_for_dr(template: Pluviation, seed: int, dr: float, tolerance: float = 0.01):
    """(mu0, bounds, search): the deposition friction that gives relative density ``dr``
    [-] on ``template``'s specimen at its fall height."""
    check_range("dr", dr, 0.0, 1.0, "-")
    bounds = cached_bounds(template, seed)
    target = bounds.void_ratio(dr)
    try:
        search = find_friction(specimen(template), seed, target, tolerance=tolerance)
    except ParameterError as err:
        raise ParameterError(f"Dr = {dr:g} (e = {target:.4g}, with e_min = {bounds.e_min:.4g} "
                             f"and e_max = {bounds.e_max:.4g}) cannot be reached: {err}") from None
    return search.friction, bounds, search


def cached_friction_for_dr(template: Pluviation, seed: int, dr: float,
                           tolerance: float = 0.01):
    """(mu0, bounds) of :func:`friction_for_dr`, the search kept in the cache: a second
    request for the same specimen, seed and Dr reads it in well under a second."""
    from ..io.packings import cached_json

    check_range("dr", dr, 0.0, 1.0, "-")
    parameters = {"dr_of": replace(specimen(template), friction=0.0).parameters(),
                  "dr": float(dr), "tolerance": float(tolerance)}

    def search():
        friction, _, found = friction_for_dr(template, seed, dr, tolerance)
        return {"friction": friction, "evaluations": found.evaluations}

    friction = cached_json("dr", parameters, seed, search)["friction"]
    return friction, cached_bounds(template, seed)
