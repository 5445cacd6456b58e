"""Quality presets (issue 16, item 5): each picks its documented settings, states the error
and cost measured for it (the numbers of docs/data/accuracy_paper_after_fix.json), and
refuses a key or a scale that would leave its settings."""

import json
import math
from pathlib import Path

import pytest

from rockimpact.errors import ParameterError
from rockimpact.scenes.impact import SCALES, ImpactScene
from rockimpact.scenes.impact.quality import (
    HEIGHTS, OUTPUTS, QUALITIES, RESOLUTION_KEYS, quality_of, quality_report,
)

MEASURED = Path(__file__).parents[1] / "docs" / "data" / "accuracy_paper_after_fix.json"
#: The standard preset at the paper's largest height and steepest inclination
#: (benchmarks/accuracy_paper_stress.toml's report)
STRESSED = Path(__file__).parents[1] / "docs" / "data" / "accuracy_paper_stress.json"
#: What the docs (page accuracy, and the CLI's help) say each preset is.
DOCUMENTED = {
    "draft": {"dem_width": 2.0, "dem_depth": 1.5, "thickness": 1.0, "element_size": 0.5,
              "subcycle": 1, "safety": 0.4, "equilibrium_time": 0.03},
    "standard": {"dem_width": 4.0, "dem_depth": 4.0, "thickness": 6.0, "element_size": 1.0,
                 "subcycle": 4, "safety": 0.8, "equilibrium_time": 0.025},
    "paper": {"dem_width": 4.0, "dem_depth": 4.0, "thickness": 6.0, "element_size": 0.5,
              "subcycle": 1, "safety": 0.25, "equilibrium_time": 0.05},
}


@pytest.mark.parametrize("name", list(QUALITIES))
def test_a_preset_picks_its_documented_settings_and_is_recognised(name):
    scene = ImpactScene.from_dict({"height": "20 m"}, quality=name)
    assert {k: getattr(scene, k) for k in DOCUMENTED[name]} == DOCUMENTED[name]
    assert scene.d50 == 0.09 and scene.farfield == "fe"
    assert scene.height == 20.0  # the launch stays the user's
    assert quality_of(scene) == name
    # the same settings given key by key are the same preset
    by_keys = ImpactScene(**{**SCALES[QUALITIES[name].scale], **QUALITIES[name].settings})
    assert quality_of(by_keys) == name
    report = quality_report(scene)
    assert report["quality"] == name
    assert report["quality_error"].startswith(f"quality {name} (")


def test_a_scene_off_every_preset_is_custom_and_states_no_error():
    for scene in (ImpactScene(**SCALES["demo"]), ImpactScene(safety=0.1),
                  ImpactScene.from_dict({}, "demo", farfield="rigid")):
        assert quality_of(scene) == "custom" and quality_report(scene) == {"quality": "custom"}
    # physics the user chooses (the material, the launch) does not leave a preset
    assert quality_of(ImpactScene.from_dict({"friction": 0.3, "theta0": 40}, quality="draft")) \
        == "draft"
    # but grains of another law say that the stated error was not measured for them
    hertz = quality_report(ImpactScene.from_dict({"contact": "hertz"}, quality="draft"))
    assert hertz["quality"] == "draft" and "NOT measured for Hertz" in hertz["quality_error"]


def test_the_presets_state_the_numbers_measured_for_them():
    """The error and cost each preset states are those of the stored campaign report
    (benchmarks/accuracy_paper_reference.toml's paper report,
    docs/data/accuracy_paper_after_fix.json)."""
    measured = json.loads(MEASURED.read_text())["presets"]
    assert sorted(measured) == sorted(QUALITIES)
    labels = {"draft": "scale = demo, safety = 0.4",  # the points they were measured on
              "standard": "safety = 0.8, element_size = 1, subcycle = 4, equilibrium_time = 0.025",
              "paper": "paper"}
    for name, preset in QUALITIES.items():
        m = measured[name]
        assert m["point"] == labels[name]
        scene = ImpactScene.from_dict({}, quality=name)
        assert (scene.dem_width, scene.safety) == {"draft": (2.0, 0.4), "standard": (4.0, 0.8),
                                                   "paper": (4.0, 0.25)}[name]
        for output in OUTPUTS:
            for height in HEIGHTS:
                key = f"{height:g}"
                assert preset.bias[output][height] == pytest.approx(m["bias"][output][key],
                                                                    abs=5e-4)
                assert preset.scatter[output][height] == pytest.approx(
                    m["scatter"][output][key], abs=5e-4)
        assert preset.cost == pytest.approx(m["cost"], rel=5e-3)
        assert preset.grains == pytest.approx(m["grains"], rel=0.01)
    # cheaper presets cost less, and none states an error it does not carry
    costs = [QUALITIES[n].cost for n in ("draft", "standard", "paper")]
    assert costs == sorted(costs) and costs[-1] == 1.0
    # the standard's measured error is within 5 % at its 95 % bound, the draft's mean within 10 %
    for name, limit, ci_weight in (("standard", 0.05, 1.0), ("draft", 0.10, 0.0)):
        assert all(abs(b) + ci_weight * ci <= limit for o in OUTPUTS
                   for b, ci in measured[name]["bias"][o].values()), name
    assert all(v == (0.0, 0.0) for o in OUTPUTS for v in QUALITIES["paper"].bias[o].values())


def test_the_standard_states_what_it_gave_at_38_6_m_and_60_deg():
    """The standard's caveat quotes its stored runs at H = 38.6 m, theta0 = 60 deg and both: every
    packing ran (none stopped by its step), paired with the paper's settings on the same
    packings, its biases and the range of its ledger as measured."""
    stressed = json.loads(STRESSED.read_text())
    point = stressed["presets"]["standard"]
    # the report's label of the preset's own settings (a changed preset leaves the JSON stale)
    assert point["point"] == ", ".join(f"{k} = {v:g}"
                                       for k, v in QUALITIES["standard"].settings.items())
    runs = stressed["against_paper"][point["point"]]
    launches = ("38.6", "4.9, theta0 = 60", "38.6, theta0 = 60")  # in the caveat's order
    assert sorted(runs) == sorted(launches)
    assert all(runs[k]["n"] == 5 and runs[k]["paired"] for k in launches)
    caveat = QUALITIES["standard"].caveat
    for output, name in (("a_z_peak_g", "a_z,peak"), ("u_z_max", "u_z,max")):
        cells = [f"{100 * b:+.1f} ± {100 * ci:.1f} %"
                 for b, ci in (point["bias"][output][k] for k in launches)]
        quoted = ", ".join(cells[:-1]) + " and " + cells[-1]
        assert f"{name} is {quoted}" in caveat or f"{name} {quoted}" in caveat, (name, quoted)
    low = min(runs[k]["ledger_residual"][0] for k in launches)
    high = max(runs[k]["ledger_residual"][1] for k in launches)
    assert f"ledger within {100 * low:.2f}-{100 * high:.2f} %" in caveat
    # the paper's settings close their ledger an order tighter, launch by launch
    for k in launches:
        assert stressed["paper_reference"][k]["ledger_residual"][1] < 0.1 * runs[k][
            "ledger_residual"][1], k


def test_a_preset_refuses_its_own_keys_given_otherwise_and_another_scale():
    with pytest.raises(ParameterError, match=r"quality 'draft' sets safety = 0.4 \[-\], and "
                                             r"safety = 0.1 \[-\] was given too"):
        ImpactScene.from_dict({"quality": "draft", "safety": 0.1})
    with pytest.raises(ParameterError, match="quality 'standard' sets dem_width = 4.0 "):
        ImpactScene.from_dict({}, quality="standard", dem_width=3.0)
    with pytest.raises(ParameterError, match="quality 'draft' is the demo scale's box .* scale "
                                             "'paper' was given as well"):
        ImpactScene.from_dict({}, "paper", quality="draft")  # both from the caller
    with pytest.raises(ParameterError, match=r"quality must be one of \['draft', 'standard', "
                                             r"'paper'\], got 'best'"):
        ImpactScene.from_dict({"quality": "best"})
    # every resolution key, also those a preset leaves at the scene's defaults
    for data, key in (({"quality": "paper", "safety": 0.1}, "safety = 0.25"),
                      ({"quality": "standard", "farfield": "rigid"}, "farfield = 'fe'"),
                      ({"quality": "standard", "element_size": 0.5}, "element_size = 1.0"),
                      ({"quality": "paper", "element_size": 1.0}, "element_size = 0.5"),
                      ({"quality": "draft", "subcycle": 4}, "subcycle = 1")):
        with pytest.raises(ParameterError, match=f"quality '{data['quality']}' sets {key} "):
            ImpactScene.from_dict(data)
    for bad in ({"quality": ["draft"]}, {"quality": "draft", "safety": [0.4]}):
        with pytest.raises(ParameterError):
            ImpactScene.from_dict(bad)
    # its own values, or its own scale, given beside it are accepted
    scene = ImpactScene.from_dict({"scale": "demo", "safety": "0.4"}, quality="draft")
    assert quality_of(scene) == "draft"


def test_a_preset_or_a_scale_given_by_the_caller_replaces_the_files():
    """As --scale replaces a file's scale, --quality replaces a file's scale and quality
    (and --scale a file's quality); both in one file must agree."""
    assert quality_of(ImpactScene.from_dict({"scale": "paper"}, quality="draft")) == "draft"
    assert ImpactScene.from_dict({"quality": "standard"}, "demo").dem_width == 2.0
    with pytest.raises(ParameterError, match="scale 'paper' was given as well"):
        ImpactScene.from_dict({"scale": "paper", "quality": "draft"})


def test_resolution_keys_are_scene_keys_and_every_preset_states_both_heights():
    assert set(RESOLUTION_KEYS) <= set(ImpactScene.__dataclass_fields__)
    for preset in QUALITIES.values():
        assert set(preset.settings) <= set(RESOLUTION_KEYS)
        for output in OUTPUTS:
            assert set(preset.bias[output]) == set(HEIGHTS)
            assert all(math.isfinite(v) and v >= 0 for v in preset.scatter[output].values())


def test_a_campaign_sweeps_the_presets_and_shows_each_scale(tmp_path):
    from rockimpact.campaign import Campaign

    path = tmp_path / "presets.toml"
    path.write_text('packings = 2\nmodels = ["dem-fe"]\n[sweep]\n'
                    'quality = ["draft", "standard", "paper"]\nheight = [4.9, 20]\n')
    runs = Campaign.from_toml(path).runs()
    assert len(runs) == 12
    for run in runs:
        assert quality_of(run.scene) == run.point["quality"]
    # a point's preset replaces the base's scale, as its keys replace the base's
    path.write_text('scale = "paper"\nmodels = ["dem-fe"]\n[[point]]\nquality = "draft"\n'
                    '[[point]]\nheight = 20\n')
    first, second = Campaign.from_toml(path).runs()
    assert first.point["quality"] == "draft" and first.scene.dem_width == 2.0
    assert second.point["quality"] == "paper" and second.scene.dem_width == 4.0
    # presets with a resolution key of their own given otherwise are refused, so that no two
    # presets' runs ever fall into one "custom" ensemble
    path.write_text('[set]\nsubcycle = 4\n[sweep]\nquality = ["draft", "paper"]\n')
    with pytest.raises(ParameterError, match="quality 'draft' sets subcycle = 1"):
        Campaign.from_toml(path)
