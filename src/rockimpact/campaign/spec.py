"""Campaign files: a base scene, the scene keys swept, the packings per point and the models
that run, every run checked before any work.

A campaign file (TOML; scene values as in scene files, ``theta0`` in degrees, any value
may carry its unit)::

    scene = "reference.toml"      # a scene file, relative to this file (optional)
    scale = "demo"                # or the scale's values (optional; the file's, else paper)
    quality = "draft"             # or a quality preset's (instead of a scale; optional)
    packings = 3                  # pluviation seeds seed, seed + 1, ... (or seeds = [1, 7])
    models = ["dem-fe", "bimpam"]
    checkpoint_every = "20 ms"    # a task that dies goes on from there (optional)

    [set]                         # scene keys of every run
    max_time = "0.1 s"

    [sweep]                       # a grid: every combination of these lists
    height = ["4.9 m", 10, 20]
    theta0 = [0, 40]

    [[point]]                     # and/or points given one by one
    height = 38.6

A *point* is one scene up to its pluviation seed; its *ensemble* is its DEM-FE runs over
the packings. ``seed`` may itself be swept (then its values are the packings). BIMPAM
depends on no packing: it runs once for each distinct launch (height, theta0, block).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

from ..errors import ParameterError
from ..scenes.impact.quality import QUALITIES, over, quality_of
from ..scenes.impact.scene import ImpactScene

#: The models a campaign may run.
MODELS = ("dem-fe", "bimpam")
#: The campaign file's own keys.
TOP_KEYS = ("scene", "scale", "quality", "packings", "seeds", "models", "checkpoint_every",
            "set", "sweep", "point")
#: The scene keys BIMPAM reads (the launch and the block).
BIMPAM_KEYS = ("height", "theta0", "block_radius", "block_mass")
#: The keys a point may set: every scene key, the scale and the quality preset.
SCENE_KEYS = tuple(f.name for f in fields(ImpactScene)) + ("scale", "quality")


@dataclass(frozen=True)
class Run:
    """One run of a campaign.

    Attributes
    ----------
    key : str
        Its name in ``DIR/runs/<key>.h5``: the model and a hash of everything it depends on.
    model : str
        "dem-fe" or "bimpam".
    point : dict
        The swept keys' values, in scene-file units (theta0 in degrees), seed excluded.
    seed : int or None
        The pluviation seed (None for BIMPAM).
    scene : ImpactScene
    """

    key: str
    model: str
    point: dict
    seed: int | None
    scene: ImpactScene


@dataclass
class Campaign:
    """What a campaign file asks for.

    Attributes
    ----------
    base : dict
        Scene-file keys of every run (the scene file's, the scale, ``[set]``).
    axes : tuple of str
        The swept keys, in the order they are given.
    points : list of dict
        Each point's values of the swept keys (scene-file units, as given).
    seeds : tuple of int or None
        The packings of every point; None when ``seed`` is an axis.
    models : tuple of str
    source : str
        The file it was read from ("" if built in Python).
    checkpoint_every : float or None
        Each DEM-FE run writes its state every that many seconds of simulated time to
        ``DIR/checkpoints/<key>.h5``, from which a task that died goes on [s]; None: never.
    """

    base: dict
    axes: tuple
    points: list
    seeds: tuple | None
    models: tuple
    source: str = ""
    checkpoint_every: float | None = None

    @classmethod
    def from_toml(cls, path) -> "Campaign":
        """Read and check a campaign file (every run's scene is built, so a bad key or value
        is refused before any work, naming the point)."""
        from ..io.toml import read_toml

        path = Path(path)
        return cls.from_dict(read_toml(path, "campaign file"), base_dir=path.parent,
                             source=str(path))

    @classmethod
    def from_dict(cls, data: dict, base_dir=".", source: str = "") -> "Campaign":
        """A campaign from the keys of a campaign file (``scene`` relative to ``base_dir``)."""
        from ..io.toml import read_toml

        unknown = sorted(set(data) - set(TOP_KEYS))
        if unknown:
            raise ParameterError(f"unknown campaign key(s) {unknown}; known: {list(TOP_KEYS)} "
                                 "(scene keys go under [set], [sweep] or [[point]])")
        base = {}
        if "scene" in data:
            if not isinstance(data["scene"], str):
                raise ParameterError(f"scene must be the path of a scene file, got "
                                     f"{data['scene']!r}")
            scene_file = Path(base_dir) / data["scene"]
            base.update(read_toml(scene_file, "scene file"))
            _check_scene_keys(base, f"scene file {scene_file}: ")
        base = over(base, {k: data[k] for k in ("scale", "quality") if k in data})
        base = over(base, _table(data, "set"))
        sweep = _table(data, "sweep")
        both = sorted(set(_table(data, "set")) & set(sweep))
        if both:
            raise ParameterError(f"{both} given both in [set] and in [sweep]: give each key once")
        for key, values in sweep.items():
            if not isinstance(values, list) or not values:
                raise ParameterError(f"[sweep] {key} must be a non-empty list of values, got "
                                     f"{values!r}")
        explicit = data.get("point", [])
        if not isinstance(explicit, list) or not all(isinstance(p, dict) for p in explicit):
            raise ParameterError("point must be a list of tables ([[point]] in TOML)")
        for keys in [sweep] + explicit:
            _check_scene_keys(keys)
        axes = tuple(dict.fromkeys(itertools.chain(sweep, *explicit)))
        grid = [dict(zip(sweep, combo)) for combo in itertools.product(*sweep.values())] \
            if sweep else []
        points = grid + [dict(p) for p in explicit] or [{}]
        models = data.get("models", list(MODELS))
        if (not isinstance(models, list) or not models
                or any(m not in MODELS for m in models)):
            raise ParameterError(f"models must be a non-empty list of {list(MODELS)}, got "
                                 f"{models!r}")
        campaign = cls(base, axes, points, _seeds(data, base, "seed" in axes),
                       tuple(dict.fromkeys(models)), source, _checkpoint_every(data))
        campaign.runs()  # every scene built and checked now
        return campaign

    # ------------------------------------------------------------ the runs
    def scene(self, point: dict, seed: int | None = None) -> ImpactScene:
        """The scene of ``point`` (and ``seed``), or an error that names the point."""
        values = over(self.base, point)
        if seed is not None:
            values["seed"] = seed
        try:
            return ImpactScene.from_dict(values)
        except ParameterError as error:
            raise ParameterError(f"point {_shown(point) or '(the base scene)'}: {error}") from None

    def runs(self) -> list[Run]:
        """Every run, DEM-FE (point by point, packing by packing) then BIMPAM (one per
        distinct launch), each once."""
        out, seen = [], set()
        out, seen, where = [], set(), {}
        axes = self.ensemble_axes()
        for point in self.points:
            seeds = [None] if self.seeds is None else self.seeds
            for seed in seeds:
                scene = self.scene(point, seed)
                # every axis, from the scene where the point leaves it to the base
                shown = file_values(scene, axes, scale_given(self.base) or "paper", point)
                if "dem-fe" in self.models:
                    key = run_key("dem-fe", scene)
                    if key in where:
                        raise ParameterError(
                            f"the campaign asks for the same run twice: point "
                            f"{_shown(where[key]) or '(the base scene)'} and point "
                            f"{_shown(point) or '(the base scene)'} give the same scene"
                            + ("" if seed is None else f" (seed {seed})"))
                    where[key] = point
                    out.append(Run(key, "dem-fe", shown, scene.seed, scene))
                key = run_key("bimpam", scene)
                if "bimpam" in self.models and key not in seen:
                    seen.add(key)  # one BIMPAM run serves every point of its launch
                    launch = {k: v for k, v in shown.items() if k in BIMPAM_KEYS}
                    out.append(Run(key, "bimpam", launch, None, scene))
        return out

    def ensembles(self) -> list[list[Run]]:
        """The runs of each point, point by point: its DEM-FE runs over the packings (its
        BIMPAM run where the campaign runs BIMPAM only)."""
        points = {}
        for run in self.runs():
            if run.model == "dem-fe" or "dem-fe" not in self.models:
                points.setdefault(json.dumps(run.point, sort_keys=True), []).append(run)
        return list(points.values())

    def ensemble_axes(self) -> tuple:
        """The keys that tell one point from another (the axes but the seed)."""
        return tuple(a for a in self.axes if a != "seed")


def run_key(model: str, scene: ImpactScene) -> str:
    """``<model>-<hash>``: the hash of what the run depends on (every scene value for a DEM-FE
    run, the launch and the block for BIMPAM; SI, JSON with sorted keys)."""
    values = scene.identity()
    if model == "bimpam":
        values = {k: values[k] for k in BIMPAM_KEYS}
    text = json.dumps({"model": model, "scene": values}, sort_keys=True, default=float)
    return f"{model}-{hashlib.sha256(text.encode()).hexdigest()[:16]}"


def file_values(scene: ImpactScene, keys, scale: str = "paper",
                point: dict | None = None) -> dict:
    """The values of ``keys`` in ``scene``, in scene-file units (theta0 in degrees, the rest
    SI; the scale as ``point`` gives it, else ``scale``; the quality preset the scene is
    of)."""
    out = {}
    for key in keys:
        if key == "scale":
            out[key] = scale_given(point or {}) or scale
        elif key == "quality":
            out[key] = quality_of(scene)
        elif key == "theta0":
            out[key] = float(f"{math.degrees(scene.theta0):.12g}")
        else:
            out[key] = getattr(scene, key)
    return out


def scale_given(values: dict) -> str | None:
    """The scale that scene keys ``values`` give: their ``scale``, or their quality preset's;
    None if neither."""
    if "scale" in values:
        return values["scale"]
    preset = QUALITIES.get(values.get("quality"))
    return preset.scale if preset is not None else None


def _table(data: dict, name: str) -> dict:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise ParameterError(f"{name} must be a table ([{name}] in TOML), got {value!r}")
    _check_scene_keys(value, f"[{name}] ")
    return value


def _check_scene_keys(keys, where: str = "") -> None:
    unknown = sorted(set(keys) - set(SCENE_KEYS))
    if unknown:
        raise ParameterError(f"{where}unknown scene key(s) {unknown}; known: {sorted(SCENE_KEYS)}")


def _seeds(data: dict, base: dict, seed_swept: bool):
    """The packings of every point: ``seeds``, or ``packings`` seeds from the scene's."""
    if seed_swept:
        if "packings" in data or "seeds" in data:
            raise ParameterError("seed is swept, so its values are the packings: give neither "
                                 "packings nor seeds")
        return None
    if "seeds" in data:
        if "packings" in data:
            raise ParameterError("give either packings or seeds, not both")
        if "seed" in base:
            raise ParameterError(f"seeds are given twice, seed = {base['seed']!r} in the scene "
                                 "or [set] and seeds = [...]: give them in seeds only")
        seeds = data["seeds"]
        if (not isinstance(seeds, list) or not seeds
                or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)):
            raise ParameterError(f"seeds must be a non-empty list of whole numbers >= 0, got "
                                 f"{seeds!r} [-]")
        if len(set(seeds)) != len(seeds):
            raise ParameterError(f"seeds must differ from each other, got {seeds!r} [-]")
        return tuple(seeds)
    n = data.get("packings", 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"packings must be a whole number >= 1, got {n!r} [-]")
    first = base.get("seed", ImpactScene.seed)
    if isinstance(first, bool) or not isinstance(first, int) or first < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {first!r} [-]")
    return tuple(range(first, first + n))


def _checkpoint_every(data: dict) -> float | None:
    """The checkpoint interval [s] (a number of seconds, or a value with its unit)."""
    from ..errors import check_positive
    from ..units import in_unit

    value = data.get("checkpoint_every")
    if value is None:
        return None
    if isinstance(value, str):
        value = in_unit("checkpoint_every", value, "s")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"checkpoint_every must be a number [s], got {value!r}")
    check_positive("checkpoint_every", value, "s")
    return float(value)


def _shown(point: dict) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in point.items())
