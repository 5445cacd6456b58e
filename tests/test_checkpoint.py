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


# ---------------------------------------------------------------- a pluviation's checkpoint
class _Stop(KeyboardInterrupt):
    """What stops a pluviation after its checkpoints (as Ctrl-C would)."""


def _checkpoints_at(monkeypatch, steps, stop_after: int | None = None):
    """A pluviation's checkpoints written at ``steps`` (instead of every so many seconds of
    wall-clock time, which depend on the machine), and the process stopped right after the
    ``stop_after``-th."""
    from rockimpact.io import checkpoint as ck

    real, count = ck.write_checkpoint, [0]

    def write_then_stop(*args, **kwargs):
        path = real(*args, **kwargs)
        count[0] += 1
        if count[0] == stop_after:
            raise _Stop
        return path

    monkeypatch.setattr(_AtSteps, "steps", frozenset(steps))
    monkeypatch.setattr(ck, "WallClock", _AtSteps)
    monkeypatch.setattr(ck, "write_checkpoint", write_then_stop)


class _AtSteps:
    """Stands for the checkpoints' WallClock: fires at the steps :attr:`steps` (pickled
    with the checkpoint, so it lives here, not inside a function)."""

    steps = frozenset()

    def __init__(self, seconds):
        pass

    def __call__(self, sim):
        return sim.step in self.steps


def _small_pluviation(**changes):
    from rockimpact.generate import PSD
    from rockimpact.generate.pluviation import Pluviation

    return Pluviation(PSD(0.03, 1.5), (0.2, 0.2, 0.17), **changes)


@pytest.fixture(scope="module")
def uninterrupted():
    """The small box's packing of seed 4, made in one go, without a checkpoint."""
    return _small_pluviation().generate(seed=4)


def _same_packing(a, a_report, b, b_report) -> list:
    """What differs between two packings and their reports (but the work's seconds and
    where they went on from)."""
    differ = [name for name in ("position", "radius", "mass", "ids")
              if not np.array_equal(getattr(a, name), getattr(b, name))]
    b_report = b_report.as_dict()
    return differ + [k for k, v in a_report.as_dict().items()
                     if k not in ("seconds", "resumed_at_step", "earlier_sessions")
                     and v != b_report[k]]


@pytest.mark.parametrize("where", ["during the rain", "at the last step"])
def test_a_stopped_pluviation_goes_on_from_its_checkpoint_to_the_same_packing(
        where, uninterrupted, tmp_path, monkeypatch):
    """A pluviation stopped after a checkpoint goes on from it to the packing and report of
    the run made in one go, bit for bit, also from a checkpoint of the step where the
    settling criterion ends the run (it is asked first, and no step is taken); its seconds
    add up the work of both sessions, and it says where it went on from and which code (the
    commit and threads) did the work before."""
    from rockimpact.generate.pluviation import _session
    from rockimpact.io.checkpoint import read_checkpoint

    whole, whole_report = uninterrupted
    last = whole_report.steps
    steps, stop = ({4000, 9000, 13000}, 3) if where == "during the rain" else ({last}, 1)
    plu, path = _small_pluviation(), tmp_path / "pluviating.h5"
    with monkeypatch.context() as mp:
        _checkpoints_at(mp, steps, stop_after=stop)
        with pytest.raises(_Stop):
            plu.generate(seed=4, checkpoint=path)
    state, attrs = read_checkpoint(path)
    assert attrs["phase"] == state["phase"] == "pluviation" and attrs["seed"] == 4
    assert attrs["step"] == max(steps)
    before = state["clock"].seconds()
    packing, report = plu.generate(seed=4, checkpoint=path)
    assert report.resumed_at_step == max(steps) and whole_report.resumed_at_step == -1
    assert report.earlier_sessions == _session(attrs) and whole_report.earlier_sessions == ""
    assert report.steps == last
    assert not _same_packing(packing, report, whole, whole_report)
    assert report.seconds > before > 0


def test_a_checkpoint_of_another_pluviation_or_run_is_refused(tmp_path, monkeypatch, capsys):
    """Going on from a checkpoint of another seed (or other parameters) would pass off
    another packing as this one: refused, naming both; so is an impact's checkpoint
    given as a pluviation's, and a pluviation's given to ``impact --restart``; so is an
    interval that is not positive, before any work."""
    from dataclasses import replace

    from rockimpact.cli import main
    from rockimpact.errors import ParameterError
    from rockimpact.io.checkpoint import read_checkpoint

    plu, path = _small_pluviation(), tmp_path / "pluviating.h5"
    with monkeypatch.context() as mp:
        _checkpoints_at(mp, {100}, stop_after=1)
        with pytest.raises(_Stop):
            plu.generate(seed=4, checkpoint=path)
    with pytest.raises(ParameterError, match=r"of another pluviation \(seed 4, .*this one: "
                                             r"seed 5"):
        plu.generate(seed=5, checkpoint=path)
    with pytest.raises(ParameterError, match="of another pluviation"):
        replace(plu, fall_height=0.3).generate(seed=4, checkpoint=path)
    with pytest.raises(ParameterError, match=r"checkpoint_every must be positive .* \[s\]"):
        plu.generate(seed=4, checkpoint=path, checkpoint_every=0)
    with pytest.raises(ParameterError, match="not a file"):
        read_checkpoint(tmp_path)
    assert main(["impact", "--restart", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "is a pluviation's checkpoint, not an impact's" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()

    from rockimpact import LinearCoulomb, ParticleState, Simulation
    from rockimpact.io.checkpoint import write_checkpoint

    grain = ParticleState.spheres(np.array([[0.0, 0.0, 1.0]]), np.array([0.05]), 2650.0)
    sim = Simulation(grain, LinearCoulomb(kn_over_d=9e7))
    write_checkpoint(path, {"sim": sim, "phase": "impact"}, sim)
    with pytest.raises(ParameterError, match=r"is an impact's \(its impact phase\), not a "
                                             r"pluviation's"):
        plu.generate(seed=4, checkpoint=path)


def test_a_pluviation_stopped_twice_names_both_earlier_sessions(uninterrupted, tmp_path,
                                                                monkeypatch):
    """Stopped in two sessions (of two commits here), the pluviation goes on from its
    second checkpoint to the packing made in one go, and its report names both sessions'
    code in order: the first one's travels in the checkpoints."""
    import rockimpact.generate.pluviation as pluviation
    from rockimpact.parallel import threading_report

    plu, path = _small_pluviation(), tmp_path / "pluviating.h5"
    for commit, step in (("first", 3000), ("second", 7000)):
        with monkeypatch.context() as mp:
            mp.setattr(pluviation, "provenance", lambda c=commit: {"git_commit": c})
            _checkpoints_at(mp, {step}, stop_after=1)
            with pytest.raises(_Stop):
                plu.generate(seed=4, checkpoint=path)
    packing, report = plu.generate(seed=4, checkpoint=path)
    threads = threading_report()["threads"]
    assert report.earlier_sessions == f"first/{threads}, second/{threads}"
    assert report.resumed_at_step == 7000
    assert not _same_packing(packing, report, *uninterrupted)


def test_the_cache_goes_on_from_an_interrupted_pluviation_and_then_removes_its_checkpoint(
        uninterrupted, tmp_path, monkeypatch):
    """cached_packing keeps a checkpoint while it pluviates: stopped, it leaves it and no
    packing; asked again, it goes on from it to the packing made in one go, saves that
    and removes the checkpoint (and one left beside a saved packing). An unreadable
    checkpoint, or one from which the run fails (a stale pickle), is set aside with a
    warning and the packing made anew; a pluviation that does not settle removes its own."""
    from rockimpact.generate.pluviation import SettlingError
    from rockimpact.io.packings import (UnreadableCacheWarning, cached_packing,
                                        checkpoint_path, goes_on)

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    plu = _small_pluviation()
    kept = checkpoint_path(plu, 4)
    with monkeypatch.context() as mp:
        _checkpoints_at(mp, {3000, 8000}, stop_after=2)
        with pytest.raises(_Stop):
            cached_packing(plu, 4)
    assert kept.exists() and goes_on(plu, 4)
    assert [p.name for p in tmp_path.glob("*.h5")] == [kept.name]
    packing, report, cached = cached_packing(plu, 4)
    assert not cached and report["resumed_at_step"] == 8000 and not kept.exists()
    assert np.array_equal(packing.position, uninterrupted[0].position)
    kept.write_bytes(b"left behind")
    assert cached_packing(plu, 4)[2] and not kept.exists()  # read from the cache now

    for seed, content in ((5, b"not a checkpoint"), (6, None)):
        kept = checkpoint_path(plu, seed)
        if content is None:  # a checkpoint that fails once read (other code's classes)
            with monkeypatch.context() as mp:
                _checkpoints_at(mp, {500}, stop_after=1)
                with pytest.raises(_Stop):
                    cached_packing(plu, seed)
            _stale_once_read(monkeypatch)
        else:
            kept.write_bytes(content)
        # said going on from the file's attributes: the stale pickle's are a pluviation's
        assert goes_on(plu, seed) == (content is None)
        with pytest.warns(UnreadableCacheWarning, match="pluviating-"):
            _, report, _ = cached_packing(plu, seed)
        assert report["resumed_at_step"] == -1 and not kept.exists()
        assert kept.with_name(kept.name + ".unreadable").exists()

    short = _small_pluviation(max_time=0.05)
    with monkeypatch.context() as mp:
        _checkpoints_at(mp, {200})
        with pytest.raises(SettlingError):
            cached_packing(short, 4)
    assert not checkpoint_path(short, 4).exists()  # going on would fail the same way


def _stale_once_read(monkeypatch):
    """Hoppers read back from a checkpoint fail as one pickled by code of another commit
    would (a field this code's hopper needs is missing); fresh ones work."""
    from rockimpact.generate.pluviation import _Hopper

    apply = _Hopper.apply

    def read_back(self, state):
        self.__dict__.update(state, stale=True)

    def stale_apply(self, sim):
        if getattr(self, "stale", False):
            raise AttributeError("'_Hopper' object has no attribute 'a_new_field'")
        apply(self, sim)

    monkeypatch.setattr(_Hopper, "__setstate__", read_back, raising=False)
    monkeypatch.setattr(_Hopper, "apply", stale_apply)
