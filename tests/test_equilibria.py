"""The end of stage iii kept in the cache: a run that starts from it gives the tables of the
run that computes stage iii, bit for bit, at any launch; the key moves with what stage iii
reads and with the code, not with the launch; an unreadable kept state is set aside."""

import dataclasses
import shutil
import warnings

import numpy as np
import pytest

from helpers import SMALL_SCENE


def _tables_differ(a, b) -> list:
    return [(name, column) for name in a.tables for column in a.tables[name].columns
            if not np.array_equal(a.tables[name][column], b.tables[name][column],
                                  equal_nan=True)]


@pytest.fixture(scope="module")
def small(tmp_path_factory, stratum_cache):
    """(scene, cache folder): the small scene, and a cache of its own holding the session's
    strata (the stratum pluviated there first if no test had made it yet)."""
    from rockimpact.scenes.impact import ImpactScene
    from rockimpact.scenes.impact.stages import pluviated_stratum

    folder = tmp_path_factory.mktemp("equilibria")
    (folder / "small.toml").write_text(SMALL_SCENE)
    scene = ImpactScene.from_toml(folder / "small.toml")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
        pluviated_stratum(scene)
    cache = folder / "cache"
    shutil.copytree(stratum_cache, cache, ignore=shutil.ignore_patterns("equilibrium-*"))
    return scene, cache


@pytest.mark.parametrize("farfield", ["fe", "fd", "rigid"])
def test_a_run_from_the_kept_equilibrium_gives_the_fresh_runs_tables_bit_for_bit(
        small, monkeypatch, farfield):
    from rockimpact.io.equilibria import equilibrium_path
    from rockimpact.scenes import impact as im

    scene, cache = small
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(cache))
    scene = dataclasses.replace(scene, farfield=farfield)
    other = dataclasses.replace(scene, height=2.5, theta0=0.0)
    first = im.run(scene)                                 # runs stage iii and keeps its end
    again = im.run(other)                                 # starts from it
    fresh = im.run(other, reuse_equilibrium=False)        # runs stage iii again
    assert first.prepared.stages["equilibrium_cached"] is False
    assert again.prepared.stages["equilibrium_cached"] is True
    assert fresh.prepared.stages["equilibrium_cached"] is False
    key = again.prepared.stages["equilibrium_key"]
    assert key == first.prepared.stages["equilibrium_key"]
    assert equilibrium_path(key).is_file()
    assert again.prepared.stages["equilibrium_steps"] == fresh.prepared.stages["equilibrium_steps"]
    assert (again.prepared.stages["equilibrium_seconds_computed"]
            == first.prepared.stages["equilibrium_seconds"])  # what it cost, for the map
    assert again.prepared.scene.height == 2.5 and again.report["stratum"]["source"] == "cache"
    assert again.summary.a_z_peak_g != first.summary.a_z_peak_g  # another launch indeed
    assert not _tables_differ(again, fresh)
    assert again.summary == fresh.summary


def test_the_key_moves_with_what_stage_iii_reads_not_with_the_launch(small, monkeypatch):
    from rockimpact.scenes.impact.stages import equilibrium_key_of, pluviated_stratum

    scene, cache = small
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(cache))
    stratum = pluviated_stratum(scene)
    key = equilibrium_key_of(scene, stratum, "numba")
    for launch in ({"height": 7.0}, {"theta0": 0.5}, {"max_time": 0.1}, {"sample_every": 3},
                   {"field_every": 0.004}):
        assert equilibrium_key_of(dataclasses.replace(scene, **launch), stratum, "numba") == key
    for setting in ({"element_size": 0.25}, {"equilibrium_time": 0.02}, {"safety": 0.2},
                    {"block_mass": 61.0}, {"restitution": 0.5}, {"farfield": "fd"}):
        assert equilibrium_key_of(dataclasses.replace(scene, **setting), stratum,
                                  "numba") != key, setting
    assert equilibrium_key_of(scene, stratum, "numpy") != key
    moved = dataclasses.replace(stratum, packing=stratum.packing.copy())
    moved.packing.position[0, 0] += 1e-12
    assert equilibrium_key_of(scene, moved, "numba") != key


def test_the_code_digest_moves_with_any_source_file(tmp_path):
    from rockimpact.io.equilibria import sources_digest

    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    before = sources_digest(tmp_path)
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    assert sources_digest(tmp_path) != before
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    assert sources_digest(tmp_path) == before
    (tmp_path / "sub" / "b.py").rename(tmp_path / "b.py")  # the same bytes, another file
    assert sources_digest(tmp_path) != before


def test_an_unreadable_kept_equilibrium_is_set_aside_and_computed_again(small, tmp_path,
                                                                        monkeypatch):
    from rockimpact.io.equilibria import equilibrium_path
    from rockimpact.io.packings import UnreadableCacheWarning
    from rockimpact.scenes import impact as im
    from rockimpact.scenes.impact.stages import equilibrium_key_of, pluviated_stratum

    scene, cache = small
    own = tmp_path / "cache"
    shutil.copytree(cache, own, ignore=shutil.ignore_patterns("equilibrium-*"))
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(own))
    short = dataclasses.replace(scene, max_time=0.002)
    path = equilibrium_path(equilibrium_key_of(short, pluviated_stratum(short), "numba"))
    path.write_bytes(b"cut short")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = im.run(short)
    assert any(issubclass(w.category, UnreadableCacheWarning) and str(path) in str(w.message)
               for w in caught)
    assert run.prepared.stages["equilibrium_cached"] is False
    assert path.with_name(path.name + ".unreadable").is_file() and path.is_file()


def test_the_least_recently_used_states_make_room_and_the_limit_is_checked(tmp_path,
                                                                           monkeypatch):
    import os

    from rockimpact.errors import ParameterError
    from rockimpact.io.equilibria import equilibria_limit, make_room

    paths = []
    for k, age in enumerate((30, 10, 20, 5)):  # seconds ago; 100 bytes each
        path = tmp_path / f"equilibrium-{k}.h5"
        path.write_bytes(b"x" * 100)
        os.utime(path, (1e9 - age, 1e9 - age))
        paths.append(path)
    (tmp_path / "other.h5").write_bytes(b"x" * 1000)  # a stratum: never counted nor deleted
    deleted = make_room(paths[0], 250)  # the oldest was just written: it stays
    assert sorted(deleted) == [paths[1], paths[2]]
    assert [p.exists() for p in paths] == [True, False, False, True]
    assert (tmp_path / "other.h5").exists()
    monkeypatch.setenv("ROCKIMPACT_EQUILIBRIA_GB", "0.5")
    assert equilibria_limit() == 5e8
    for bad in ("-1", "lots", "inf", "nan"):
        monkeypatch.setenv("ROCKIMPACT_EQUILIBRIA_GB", bad)
        with pytest.raises(ParameterError, match=f"ROCKIMPACT_EQUILIBRIA_GB .*{bad!r}"):
            equilibria_limit()


class _Foreign:
    """A class of code outside rockimpact and its libraries (this test module)."""


def test_a_state_that_names_other_code_is_never_kept(small, tmp_path, monkeypatch):
    """Other code is not in the key: neither a state whose pickle names its classes, nor the
    stage iii of a far-field backend that it builds, is kept."""
    from rockimpact.farfield.backends import (
        FarFieldBackend, far_field_backend, register_far_field, unregister_far_field,
    )
    from rockimpact.io.checkpoint import pickled
    from rockimpact.io.equilibria import foreign_modules
    from rockimpact.scenes import impact as im

    assert foreign_modules(["__main__", "numpy.linalg", "rockimpact.io", "builtins", "mine",
                            "mine.sub"]) == ["__main__", "mine", "mine.sub"]
    _, modules = pickled({"x": _Foreign(), "a": np.zeros(2)})
    assert foreign_modules(modules) == [__name__]
    scene, cache = small
    own = tmp_path / "cache"
    shutil.copytree(cache, own, ignore=shutil.ignore_patterns("equilibrium-*"))
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(own))
    rigid = far_field_backend("rigid")
    register_far_field(FarFieldBackend("walls_of_mine", "rigid, built here",
                                       lambda mesh, material=None, backend="numba":
                                       rigid.build(mesh, material, backend), geostatic=False))
    try:
        mine = dataclasses.replace(scene, farfield="walls_of_mine", max_time=0.002)
        for _ in range(2):
            run = im.run(mine)
            assert not run.prepared.stages["equilibrium_cached"]
            assert "equilibrium_key" not in run.prepared.stages
    finally:
        unregister_far_field("walls_of_mine")
    assert not list(own.glob("equilibrium-*"))
