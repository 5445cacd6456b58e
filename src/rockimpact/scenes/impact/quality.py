"""Quality presets of the coupled impact (``--quality``, scene key ``quality``): the cheapest
settings measured to stay within a stated error of the paper's, and the paper's own.

A preset fixes the *resolution* of a scene (:data:`RESOLUTION_KEYS`: the DEM box, the far
field's extent and elements, the time step, the grain size, the backend); the launch and
the material stay the user's. Each preset carries what was measured for it on the paper's
reference test (H = 4.9 and 20 m, theta0 = 0, Table 2-3's material, five packings: the
draft's of its own strata, the standard's and the paper's of the paper's;
``benchmarks/accuracy_paper_reference.toml`` after the spring-sign fix of 2026-12-25, its
report stored in ``docs/data/accuracy_paper_after_fix.json``; docs page *accuracy*):

- the bias of its ensemble mean against the paper preset's, with its 95 % interval
  (Welch's for a preset of its own strata, Student's on the differences stratum by stratum
  for one on the paper's own);
- the scatter of one packing (the relative standard deviation over the packings), which
  every single run carries on top, whatever its preset;
- its cost: the particle-steps of stage iii and the impact per run, over the paper
  preset's, and the grains of its stratum.

A scene is said to be of a preset when its resolution keys are the preset's
(:func:`quality_of`), however they were given; otherwise it is "custom".
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

from ...errors import ParameterError

#: The keys a preset decides; a scene whose values of these are a preset's is of that preset.
RESOLUTION_KEYS = ("dem_width", "dem_depth", "thickness", "element_size", "d50", "safety",
                   "subcycle", "farfield", "equilibrium_time", "max_time")
#: The outputs whose error a preset states.
OUTPUTS = ("a_z_peak_g", "u_z_max")
#: Where the presets' numbers were measured [m] (fall heights of the reference test).
HEIGHTS = (4.9, 20.0)


@dataclass(frozen=True)
class Quality:
    """A preset: a scale, the keys it sets on top of it, and what was measured for it.

    Attributes
    ----------
    name : str
    scale : str
        The scale it starts from (:data:`~rockimpact.scenes.impact.scene.SCALES`).
    settings : dict
        Scene keys over the scale's (SI).
    bias : dict
        {output: {height: (relative difference of the ensemble mean from the paper
        preset's, its 95 % half-width)}} [-]; zero for the paper preset.
    scatter : dict
        {output: {height: one packing's relative standard deviation}} [-].
    cost : float
        Particle-steps of a run (stage iii and the impact) over the paper preset's, at the
        heights' mean [-].
    grains : int
        About how many grains its stratum holds [-].
    what : str
        Its settings, in words.
    caveat : str
        What it is known to get wrong, in words ("" for nothing known).
    """

    name: str
    scale: str
    settings: dict = field(default_factory=dict)
    bias: dict = field(default_factory=dict)
    scatter: dict = field(default_factory=dict)
    cost: float = 1.0
    grains: int = 0
    what: str = ""
    caveat: str = ""

    def describe(self) -> str:
        """One line: the preset's measured error and cost."""
        def pair(table, output, signed):
            cells = []
            for height in HEIGHTS:
                value = table[output][height]
                cells.append(f"{100 * value[0]:+.1f} ± {100 * value[1]:.1f} %" if signed
                             else f"{100 * value:.0f} %")
            return " / ".join(cells)

        heights = " / ".join(f"{h:g}" for h in HEIGHTS)
        bias = ("" if self.name == "paper" else
                f"bias of the mean against the paper's settings (95 %) a_z,peak "
                f"{pair(self.bias, 'a_z_peak_g', True)}, u_z,max "
                f"{pair(self.bias, 'u_z_max', True)}; ")
        return (f"quality {self.name} ({self.what}) at H = {heights} m: {bias}one packing "
                f"scatters a_z,peak by {pair(self.scatter, 'a_z_peak_g', False)} and u_z,max "
                f"by {pair(self.scatter, 'u_z_max', False)}"
                + (f"; {self.caveat}" if self.caveat else "")
                + f"; {self.cost:.2g} x the paper's particle-steps, {self.grains:,} grains "
                "(these measured on the paper's reference test, theta0 = 0)")


def _table(a49, a20, u49, u20) -> dict:
    return {"a_z_peak_g": {4.9: a49, 20.0: a20}, "u_z_max": {4.9: u49, 20.0: u20}}


#: The presets, measured on 2026-12-25 after the spring-sign fix
#: (benchmarks/accuracy_paper_reference.toml: five packings at H = 4.9 and 20 m, the draft's
#: its own, the standard's the paper's own, the difference then stratum by stratum). Their
#: numbers are those of docs/data/accuracy_paper_after_fix.json (a test checks it). The
#: standard was safety 0.4 with the paper's 50 ms of stage iii until then (within 0.5 %, at
#: 0.62 of the cost); the step of 0.8 alone costs 0.31 (safety 1.0 as much: the settling
#: law caps the step at 0.81), stage iii halved takes it to 0.23 (docs page accuracy).
#: The 3 m cube (0.42 of the particle-steps at the paper's step) is within 3.1 % on average
#: after the fix (5.4-7.4 % low before it, inside the intervals), on its own packings, so
#: bounded by their scatter (15 % at 4.9 m), not paired. The draft is within 5 % on a_z,peak
#: and 8 % on u_z,max by its mean, but its interval spans 10-15 % and its rebound is 2.5-2.8
#: times the paper scale's. The standard away from the heights it was chosen at (its
#: caveat's numbers): benchmarks/accuracy_paper_stress.toml, H = 38.6 m, theta0 = 60 deg and
#: both, on the paper's five packings pair by pair, its report
#: docs/data/accuracy_paper_stress.json (a test checks the caveat against it).
QUALITIES = {
    "draft": Quality(
        "draft", "demo", {"safety": 0.4},
        bias=_table((0.0463, 0.1465), (0.0033, 0.0950), (-0.0753, 0.1032), (-0.0508, 0.0697)),
        scatter=_table(0.0983, 0.0767, 0.0778, 0.0527), cost=0.0424, grains=12_750,
        what="the demo's 2 m x 2 m x 1.5 m box in 1 m of far field, safety 0.4",
        caveat="e_z 2.5-2.8 times the paper scale's (the small box's wave comes back)"),
    "standard": Quality(
        "standard", "paper",
        {"safety": 0.8, "element_size": 1.0, "subcycle": 4, "equilibrium_time": 0.025},
        bias=_table((-0.0127, 0.0123), (-0.0020, 0.0301), (0.0046, 0.0050), (0.00152, 0.0070)),
        scatter=_table(0.0983, 0.0339, 0.0773, 0.0441), cost=0.2268, grains=140_600,
        what="the paper's 4 m cube in 6 m of far field of 1 m elements subcycled by 4, "
             "safety 0.8, stage iii 25 ms",
        caveat="its step is 0.8 of the critical one, so its energy ledger closes to 0.65-0.84 % "
               "(the paper's settings: 0.05-0.08 %); checked at H = 38.6 m, at theta0 = 60 deg "
               "(4.9 m) and at 38.6 m with theta0 = 60 deg too, where it held and its a_z,peak "
               "is +0.8 ± 4.0 %, -0.5 ± 4.7 % and +2.0 ± 2.9 % off the paper's settings', "
               "u_z,max +0.3 ± 0.3 %, +0.4 ± 1.2 % and +0.4 ± 1.1 %, its ledger within "
               "0.28-1.60 %"),
    "paper": Quality(
        "paper", "paper", {},
        bias=_table((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)),
        scatter=_table(0.0933, 0.0402, 0.0751, 0.0480), cost=1.0, grains=140_600,
        what="the paper's 4 m cube in 6 m of far field, l = 0.5 m, safety 0.25, "
             "stage iii 50 ms"),
}


def over(lower: dict, higher: dict) -> dict:
    """Scene keys ``higher`` over ``lower``: a ``scale`` or ``quality`` that ``higher`` gives
    replaces both of ``lower``'s (a preset and a scale are two ways to say one thing)."""
    merged = {**lower, **higher}
    if "scale" in higher or "quality" in higher:
        for key in ("scale", "quality"):
            if key not in higher:
                merged.pop(key, None)
    return merged


def preset_values(name: str) -> dict:
    """Every resolution key's value under preset ``name``: the scene's defaults, its scale's
    and its own settings (SI)."""
    from .scene import SCALES, ImpactScene

    preset = QUALITIES[name]
    values = {k: ImpactScene.__dataclass_fields__[k].default for k in RESOLUTION_KEYS}
    values.update({**SCALES[preset.scale], **preset.settings})
    return values


def quality_values(name, scale: str | None, given: dict) -> dict:
    """The resolution keys of preset ``name`` (:func:`preset_values`), checked against a
    ``scale`` given beside it (at the same level) and the scene keys ``given`` (SI): a
    resolution key given with another value than the preset's is refused, since its stated
    error holds only for its own settings."""
    from .scene import UNITS

    if not isinstance(name, str) or name not in QUALITIES:
        raise ParameterError(f"quality must be one of {list(QUALITIES)}, got {name!r}")
    preset = QUALITIES[name]
    if scale is not None and scale != preset.scale:
        raise ParameterError(f"quality {name!r} is the {preset.scale} scale's box with its own "
                             f"settings; scale {scale!r} was given as well: give one of them")
    values = preset_values(name)
    clashes = [k for k in values if k in given and not _same(k, given[k], values[k])]
    if clashes:
        sets = ", ".join(f"{k} = {values[k]!r} [{UNITS[k]}]" for k in clashes)
        also = ", ".join(f"{k} = {given[k]!r} [{UNITS[k]}]" for k in clashes)
        raise ParameterError(f"quality {name!r} sets {sets}, and {also} was given too: drop the "
                             "key or the preset (a preset's stated error holds only for its "
                             "own settings)")
    return values


def quality_of(scene) -> str:
    """The preset whose resolution keys ``scene`` has, or "custom"."""
    for name in QUALITIES:
        if all(_same(k, getattr(scene, k), v) for k, v in preset_values(name).items()):
            return name
    return "custom"


def quality_report(scene) -> dict:
    """What the impact's report says of its preset: its name ("custom" for none) and, for a
    preset, its measured error and cost (:meth:`Quality.describe`)."""
    name = quality_of(scene)
    out = {"quality": name}
    if name != "custom":
        out["quality_error"] = QUALITIES[name].describe() + (
            "; NOT measured for Hertz-Mindlin or crushable grains, which this scene has"
            if scene.contact != "linear" else "")
    return out


def _same(key: str, a, b) -> bool:
    """Whether a given value ``a`` of ``key`` is the preset's ``b`` (numbers to 1e-12)."""
    if isinstance(b, str):
        return a == b
    if isinstance(a, bool) or not isinstance(a, numbers.Real):
        raise ParameterError(f"{key} must be a number, got {a!r}")
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
