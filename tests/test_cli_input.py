"""Bad input on the command line: each refused before any work, with a message that names
the flag or key, its value and its unit, no traceback, and nothing of an earlier run lost."""

import pytest

from rockimpact.cli import main

BAD = [  # (arguments, what the message says); {tmp} is a fresh folder, {file} a file in it
    (["impact", "{tmp}/nothere.toml"], "scene file {tmp}/nothere.toml does not exist"),
    (["impact", "{tmp}"], "scene file {tmp} is a folder, not a TOML file"),
    (["impact", "--scale", "demo", "--out", "{file}"], "--out {file} is a file, not a folder"),
    (["impact", "--theta", "-10"], "--theta must lie in [0, 90) [deg], got -10 [deg]"),
    (["impact", "{tmp}/steep.toml"], "theta0 must lie in [0, 90) [deg], got 90 [deg]"),
    (["impact", "{tmp}/fast.toml", "--out", "{tmp}/run"],
     "safety must lie in (0, 1] (a fraction of the critical time step), got 5 [-]"),
    (["impact", "{tmp}/skin.toml", "--out", "{tmp}/run"],
     "fast_skin must be finite and >= 1, got 0.5 [-]"),
    (["impact", "--quality", "draft", "--scale", "paper"],
     "quality 'draft' is the demo scale's box with its own settings; scale 'paper' was given"),
    (["impact", "{tmp}/fast.toml", "--quality", "draft"],
     "quality 'draft' sets safety = 0.4 [-], and safety = 5 [-] was given too"),
    (["demo", "--theta", "95", "--out", "{tmp}/demo"], "--theta must lie in [0, 90) [deg], got 95"),
    (["bimpam", "--set", "phi=abc"], "--set phi must be a number, got 'abc'"),
    (["bimpam", "--set", "phi=95"], "as given in Table 4's units: phi = 95 [deg]"),
    (["bimpam", "--option", "tip_rounding=abc"], "--option tip_rounding must be a number"),
    (["bimpam", "--theta", "90"], "--theta must lie in [0, 90) deg, got 90 [deg]"),
    (["bimpam", "sweep", "--heights", "-1", "4.9", "--out", "{tmp}/sweep"],
     "--heights must be positive and finite, got -1 [m] (entry 0)"),
    (["stratum", "--size", "1", "1", "1", "--seed", "-1"], "--seed must be a whole number >= 0, got -1"),
    (["stratum", "--size", "1", "1", "1", "--mu0", "-0.2"], "--mu0 must be non-negative"),
    (["stratum", "--size", "1", "1", "1", "--rain-stiffness", "2"],
     "--rain-stiffness must lie in (0, 1] (a fraction of the law's stiffness), got 2 [-]"),
]


@pytest.mark.parametrize("argv, message", BAD, ids=[" ".join(a[:3]) for a, _ in BAD])
def test_bad_input_is_refused_by_name_before_any_work(argv, message, tmp_path, capsys):
    (tmp_path / "steep.toml").write_text("theta0 = 90\n")
    (tmp_path / "fast.toml").write_text("scale = 'demo'\nsafety = 5\n")
    (tmp_path / "skin.toml").write_text("scale = 'demo'\nfast_skin = 0.5\n")
    (tmp_path / "a.file").write_text("")
    fill = {"tmp": str(tmp_path), "file": str(tmp_path / "a.file")}
    assert main([a.format(**fill) for a in argv]) == 2
    err = capsys.readouterr().err
    assert message.format(**fill) in err and "Traceback" not in err
    assert not (tmp_path / "run" / "scene.toml").exists()  # nothing written for a bad scene


@pytest.mark.parametrize("command, result", [("impact", "impact.h5"), ("demo", "demo.h5")])
def test_a_rerun_into_a_folder_with_results_is_refused_unless_overwrite(command, result,
                                                                        tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / result).write_bytes(b"an earlier run")
    args = [command, "--out", str(out)] + (["--scale", "demo"] if command == "impact" else [])
    assert main(args) == 2
    assert f"already holds {result} of an earlier run" in capsys.readouterr().err
    assert (out / result).read_bytes() == b"an earlier run"
    assert sorted(p.name for p in out.iterdir()) == [result]


def test_the_version_is_printed(capsys):
    from rockimpact import __version__

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"rockimpact {__version__}"


def test_an_impact_that_must_pluviate_says_so_and_how_long_before_it_starts(tmp_path,
                                                                             monkeypatch, capsys):
    """Without a cached stratum the paper scale says, before any work, that it rains about
    150,000 grains and for how long by the estimate (the 4 m cube took 17-22 minutes here on
    2026-12-25), and whether it goes on from an interrupted one; a cached stratum says
    nothing."""
    from rockimpact import cli
    from rockimpact.scenes import impact as im

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    cli._announce_pluviation(im.ImpactScene())
    err = capsys.readouterr().err
    _, seconds = im.ImpactScene().pluviation().estimate(1)
    assert 10 * 60 < seconds < 40 * 60
    assert (f"pluviating about 150,000 grains into 4 x 4 x 4 m first, roughly "
            f"{seconds / 60:.0f} min") in err
    # an interrupted pluviation's checkpoint: the run goes on from it, and says so; an
    # unreadable file is set aside instead, and the pluviation starts anew
    import h5py

    from rockimpact.io.packings import checkpoint_path

    going_on = "4 x 4 x 4 m first (going on from the checkpoint of an interrupted one), roughly"
    path = checkpoint_path(im.ImpactScene().pluviation(), 1)
    path.write_bytes(b"")
    cli._announce_pluviation(im.ImpactScene())
    assert going_on not in capsys.readouterr().err
    with h5py.File(path, "w") as f:
        f.attrs["phase"] = "pluviation"
        f.create_dataset("state", data=b"")
    cli._announce_pluviation(im.ImpactScene())
    assert going_on in capsys.readouterr().err
    monkeypatch.setattr("rockimpact.io.packings.is_cached", lambda *a: True)
    cli._announce_pluviation(im.ImpactScene())
    assert capsys.readouterr().err == ""


def test_a_second_stratum_dr_call_reads_its_search_from_the_cache(tmp_path, monkeypatch,
                                                                   capsys):
    """``stratum --dr`` keeps the bounds and the mu0 it found: the same call again
    pluviates nothing but the (cached) full box, and reports the same mu0."""
    import json

    import rockimpact.generate.density as density

    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path))
    args = ["stratum", "--size", "0.5", "0.5", "0.5", "--dr", "0.5", "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    monkeypatch.setattr(density, "find_friction", lambda *a, **k: pytest.fail("searched again"))
    monkeypatch.setattr(density, "density_bounds", lambda *a, **k: pytest.fail("bounds again"))
    assert main(args) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["cached"] and second["mu0"] == first["mu0"] and second["e"] == first["e"]


def test_an_unstable_run_says_so_and_writes_no_result(tmp_path, monkeypatch, capsys):
    from rockimpact import EnergyGrowthError
    from rockimpact.scenes import impact as im

    def unstable(*args, **kwargs):
        raise EnergyGrowthError("step 780 (t = 0.041 s): the coupled energy ledger gained 4.8e+04 J")

    monkeypatch.setattr(im, "prepare", lambda *args, **kwargs: None)
    monkeypatch.setattr(im, "run", unstable)
    code = main(["impact", "--scale", "demo", "--quiet", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 3
    assert "went unstable: step 780 (t = 0.041 s)" in err and "no result written" in err
    assert not (tmp_path / "run" / "impact.h5").exists()
