"""Checkpoint and restart of one impact: a run that goes on from a checkpoint written in
stage iii or in the impact gives the uninterrupted run's tables bit for bit (same backend,
threads and machine), and writing checkpoints changes nothing. (The runs here run their own
stage iii, ``--fresh-equilibrium``, :mod:`rockimpact.io.equilibria`.)"""

import contextlib
import io
import json
import re

import numpy as np
import pytest

from helpers import SMALL_SCENE


def impact(*args) -> tuple[int, dict]:
    from rockimpact.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["impact", *map(str, args), "--json", "--quiet"])
    return code, json.loads(buffer.getvalue()) if code == 0 else {}


def same_tables(a: dict, b: dict) -> list:
    """The columns of the block, energy, probe and velocity-field tables that differ between
    two runs."""
    assert "field" in a and "field" in b
    return [(name, column) for name in ("block", "energy", "probes", "field")
            for column in a[name]
            if not np.array_equal(a[name][column], b[name][column], equal_nan=True)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory, stratum_cache):
    """The small impact without checkpoints, with one every 4 ms, and restarted from the
    last of those (in the impact); each records the velocity field every 5 ms."""
    folder = tmp_path_factory.mktemp("checkpoints")
    (folder / "scene.toml").write_text(SMALL_SCENE + 'field_every = "5 ms"\n')
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
        # both run stage iii, so that a checkpointer writes in it too
        plain = impact(folder / "scene.toml", "--out", folder / "plain", "--fresh-equilibrium")
        written = impact(folder / "scene.toml", "--out", folder / "written",
                         "--checkpoint-every", 0.004, "--fresh-equilibrium")
        restarted = impact("--restart", folder / "written" / "checkpoint.h5", "--out",
                           folder / "restarted")
    return folder, plain, written, restarted


def test_a_restart_in_the_impact_gives_the_uninterrupted_tables_bit_for_bit(runs):
    from rockimpact.io.checkpoint import read_checkpoint
    from rockimpact.io.results import read_results

    folder, plain, written, restarted = runs
    assert plain[0] == written[0] == restarted[0] == 0
    _, attrs = read_checkpoint(folder / "written" / "checkpoint.h5")
    assert attrs["phase"] == "impact" and attrs["time"] > 0.01  # after stage iii's 10 ms
    a, b, c = (read_results(folder / name / "impact.h5")
               for name in ("plain", "written", "restarted"))
    assert not same_tables(a, b)  # writing checkpoints changes nothing
    assert not same_tables(a, c)  # going on from one neither
    assert a["summary"]["a_z_peak_g"] == c["summary"]["a_z_peak_g"] > 5
    restarted = c["summary"]["restarted_at_step"]
    stage_iii = c["summary"]["stages.equilibrium_steps"]
    assert stage_iii < restarted < stage_iii + c["summary"]["steps"]  # inside the impact
    assert a["summary"]["restarted_at_step"] == -1


def test_a_restart_in_stage_iii_gives_the_uninterrupted_tables_bit_for_bit(runs, stratum_cache,
                                                                          monkeypatch):
    from rockimpact.io.checkpoint import Checkpoints, read_checkpoint
    from rockimpact.io.results import read_results
    from rockimpact.scenes import impact as im

    folder = runs[0]
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    path = folder / "stage_iii" / "checkpoint.h5"
    # stage iii lasts 10 ms: its last checkpoint is at 8 ms
    scene = im.ImpactScene.from_toml(folder / "scene.toml")
    im.prepare(scene, checkpoints=Checkpoints(path, 0.004), reuse_equilibrium=False)
    _, attrs = read_checkpoint(path)
    assert attrs["phase"] == "equilibrium" and 0.006 < attrs["time"] < 0.01
    again = im.resume(path)
    plain = read_results(folder / "plain" / "impact.h5")
    assert not same_tables(plain, {k: again.tables[k].as_dict() for k in again.tables})
    assert again.report["restarted_at_step"] == attrs["step"]


def test_a_checkpoint_of_the_step_that_ends_stage_iii_goes_on_to_the_same_tables(
        runs, stratum_cache, monkeypatch):
    """A checkpoint every step: the last one is of the step at which stage iii stops (its
    stop criterion is asked after the checkpoint); going on from it asks it first."""
    from rockimpact.io.checkpoint import Checkpoints, read_checkpoint
    from rockimpact.io.results import read_results
    from rockimpact.scenes import impact as im

    folder = runs[0]
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    path = folder / "every_step" / "checkpoint.h5"
    scene = im.ImpactScene.from_toml(folder / "scene.toml")
    prepared = im.prepare(scene, checkpoints=Checkpoints(path, 1e-9), reuse_equilibrium=False)
    state, attrs = read_checkpoint(path)
    assert attrs["step"] == prepared.stages["equilibrium_steps"]  # the last step of stage iii
    again = im.resume((state, attrs))
    plain = read_results(folder / "plain" / "impact.h5")
    assert not same_tables(plain, {k: again.tables[k].as_dict() for k in again.tables})


@pytest.mark.parametrize("args, message", [
    (["--restart", "missing.h5", "--height", "2"], "--restart goes on .* give no --height"),
    (["--restart", "missing.h5", "--quality", "draft"], "give no --quality"),
    (["--restart", "missing.h5"], "--restart missing.h5 is not a checkpoint"),
    (["--scale", "demo", "--checkpoint-every", "-1"],
     r"--checkpoint-every must be positive .* \[s\]"),
    (["--scale", "demo", "--checkpoint-every", "0.01", "--paraview"],
     "--paraview and --checkpoint-every"),
])
def test_bad_restarts_are_refused_before_any_work(args, message, tmp_path, capsys):
    from rockimpact.cli import main

    assert main(["impact", *args, "--out", str(tmp_path / "o")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "o").exists()
