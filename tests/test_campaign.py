"""Campaigns: the file expands into the runs it names and refuses bad input before any work;
the ensemble interval has its stated coverage; a campaign on a local Dask cluster writes one
file per run, resumes where it stopped (reproducing a deleted run bit for bit) and rebuilds
its tables from the files alone."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rockimpact.campaign import Campaign, execute, interval, report
from rockimpact.errors import ParameterError

from helpers import SMALL_SCENE

def test_a_grid_and_listed_points_give_every_run_once_bimpam_once_per_launch():
    c = Campaign.from_dict({"scale": "demo", "packings": 2,
                            "sweep": {"height": ["4.9 m", 10.0], "theta0": [0, 20],
                                      "farfield": ["fe", "rigid"]},
                            "point": [{"height": 20.0}]})
    runs = c.runs()
    dem = [r for r in runs if r.model == "dem-fe"]
    bimpam = [r for r in runs if r.model == "bimpam"]
    assert len(c.points) == 2 * 2 * 2 + 1 and len(dem) == 9 * 2
    # BIMPAM depends on the launch, not on the far field or the packing
    assert len(bimpam) == 2 * 2 + 1
    assert len({r.key for r in runs}) == len(runs)
    assert {r.seed for r in dem} == {1, 2}  # the scene's seed and the next
    # a listed point's other axes come from the base scene
    listed = [r for r in dem if r.point == {"height": 20.0, "theta0": 0.0, "farfield": "fe"}]
    assert len(listed) == 2 and listed[0].scene.theta0 == 0.0
    assert {tuple(r.point) for r in bimpam} == {("height", "theta0")}
    inclined = next(r for r in dem if r.point.get("theta0") == 20)
    assert inclined.scene.theta0 == pytest.approx(math.radians(20))  # degrees in the file
    assert inclined.scene.dem_width == 2.0  # the demo scale under every point
    assert c.ensemble_axes() == ("height", "theta0", "farfield") and c.checkpoint_every is None
    assert Campaign.from_dict({"scale": "demo", "checkpoint_every": "20 ms"}).checkpoint_every \
        == pytest.approx(0.02)


def test_a_swept_seed_is_the_ensemble_and_the_keys_follow_the_scene():
    c = Campaign.from_dict({"scale": "demo", "models": ["dem-fe"],
                            "sweep": {"seed": [3, 5], "height": [4.9]}})
    runs = c.runs()
    assert [r.seed for r in runs] == [3, 5] and c.ensemble_axes() == ("height",)
    same = Campaign.from_dict({"scale": "demo", "models": ["dem-fe"], "seeds": [3, 5],
                               "set": {"height": "4.9 m"}})
    assert [r.key for r in same.runs()] == [r.key for r in runs]
    other = Campaign.from_dict({"scale": "demo", "models": ["dem-fe"], "seeds": [3],
                                "set": {"height": 5.0}})
    assert other.runs()[0].key not in {r.key for r in runs}


@pytest.mark.parametrize("data, message", [
    ({"sweeps": {"height": [1]}}, r"unknown campaign key\(s\) \['sweeps'\]"),
    ({"sweep": {"hieght": [1]}}, r"unknown scene key\(s\) \['hieght'\]"),
    ({"set": {"mass": 1}}, r"\[set\] unknown scene key\(s\) \['mass'\]"),
    ({"sweep": {"height": 4.9}}, r"\[sweep\] height must be a non-empty list"),
    ({"sweep": {"height": [4.9, -1.0]}}, r"point height = -1.0: height must be positive .*\[m\]"),
    ({"point": [{"theta0": 95}]}, r"point theta0 = 95: theta0 must lie in \[0, 90\) \[deg\]"),
    ({"sweep": {"height": ["5 kg"]}}, r"height = '5 kg' is not in units of m"),
    ({"packings": 0}, r"packings must be a whole number >= 1, got 0 \[-\]"),
    ({"seeds": [1, 1]}, r"seeds must differ"),
    ({"seeds": [1], "packings": 2}, r"either packings or seeds"),
    ({"sweep": {"seed": [1, 2]}, "packings": 2}, r"seed is swept"),
    ({"models": ["fem"]}, r"models must be a non-empty list of \['dem-fe', 'bimpam'\]"),
    ({"sweep": {"height": [2.0, 2.0]}},
     r"the same run twice: point height = 2.0 and point height = 2.0 .*\(seed 1\)"),
    ({"set": {"height": 2.0}, "sweep": {"height": [3.0]}}, r"\['height'\] given both"),
    ({"set": {"seed": 4}, "seeds": [1, 2]}, r"seeds are given twice"),
    ({"checkpoint_every": -0.1}, r"checkpoint_every must be positive and finite, got -0.1 \[s\]"),
    ({"checkpoint_every": "2 m"}, r"checkpoint_every = '2 m' is not in units of s"),
])
def test_bad_campaigns_are_refused_before_any_work_naming_key_value_and_unit(data, message):
    with pytest.raises(ParameterError, match=message):
        Campaign.from_dict({"scale": "demo", **data})


def test_a_campaign_file_reads_its_scene_relative_to_itself(tmp_path):
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "small.toml").write_text(SMALL_SCENE)
    (tmp_path / "c.toml").write_text('scene = "scenes/small.toml"\n[sweep]\nheight = [1, 2]\n')
    c = Campaign.from_toml(tmp_path / "c.toml")
    assert {r.scene.dem_width for r in c.runs()} == {1.0}
    (tmp_path / "bad.toml").write_text('scene = "missing.toml"\n')
    with pytest.raises(ParameterError, match="scene file .*missing.toml does not exist"):
        Campaign.from_toml(tmp_path / "bad.toml")


def test_the_example_campaign_files_are_valid():
    examples = Path(__file__).parents[1] / "examples"
    runs = {path.stem: len(Campaign.from_toml(path).runs())
            for path in [*examples.glob("campaign*.toml"), *examples.glob("paper/*.toml")]}
    assert runs == {"campaign_demo": 12, "fig03_reference": 6, "fig05_friction": 10,
                    "fig03_reference_stiff": 6, "fig05_friction_stiff": 10,
                    "fig06_heights": 24, "fig06_heights_stiff": 24, "fig07_velocity_field": 6,
                    "fig10_inclined": 16, "fig10_inclined_stiff": 16, "fig14_cu": 10,
                    "fig14_cu_stiff": 10, "fig15_crushing": 42}


def test_the_interval_is_students_and_covers_the_mean_95_percent_of_the_time():
    n, mean, std, half = interval([1.0, 2.0, 3.0, float("nan"), None])
    # t_{0.975, 2} = 4.3027 (any table of Student's t)
    assert (n, mean, std) == (3, 2.0, 1.0) and half == pytest.approx(4.3027 / math.sqrt(3),
                                                                     rel=1e-4)
    assert math.isnan(interval([5.0])[3]) and interval([5.0])[1] == 5.0
    rng = np.random.default_rng(7)
    samples = rng.normal(3.0, 2.0, size=(4000, 5))
    covered = 0
    for row in samples:
        _, m, _, h = interval(row)
        covered += abs(m - 3.0) <= h
    assert covered / len(samples) == pytest.approx(0.95, abs=0.012)  # 3.5 binomial sigmas


@pytest.fixture(scope="module")
def small_campaign(tmp_path_factory, stratum_cache):
    """Two heights x two packings of the 1 m stratum and BIMPAM, on a local cluster of two
    workers, the velocity field recorded every 5 ms."""
    import os

    folder = tmp_path_factory.mktemp("campaign")
    (folder / "small.toml").write_text(SMALL_SCENE)
    (folder / "heights.toml").write_text(
        'scene = "small.toml"\npackings = 2\n[set]\nfield_every = "5 ms"\n'
        '[sweep]\nheight = ["1 m", 2.0]\n')
    old = os.environ.get("ROCKIMPACT_CACHE")
    os.environ["ROCKIMPACT_CACHE"] = str(stratum_cache)
    try:
        c = Campaign.from_toml(folder / "heights.toml")
        outcome = execute(c, folder / "out", workers=2, progress=False, say=lambda text: None)
        yield c, folder, outcome
    finally:
        if old is None:
            os.environ.pop("ROCKIMPACT_CACHE")
        else:
            os.environ["ROCKIMPACT_CACHE"] = old


def test_a_campaign_writes_one_file_per_run_and_gathers_their_ensembles(small_campaign):
    from scipy.stats import t

    from rockimpact.campaign import OUTPUTS
    from rockimpact.io.results import read_results
    from rockimpact.parallel import available_cores

    c, folder, outcome = small_campaign
    out = folder / "out"
    assert not outcome.failed and len(outcome.ran) == 6 and outcome.workers == 2
    assert len(outcome.equilibria) == 2  # a stage iii a packing, shared by its two heights
    assert outcome.threads_per_worker == max(1, available_cores() // 2)
    gathered, paths = report(c, out)
    assert not gathered.missing and len(gathered.rows) == 6
    for run in c.runs():
        r = read_results(out / "runs" / f"{run.key}.h5")
        assert r["attrs"]["campaign_model"] == run.model
        assert json.loads(r["attrs"]["campaign_point"]) == run.point
        if run.model == "dem-fe":  # its packing's seed, stored with it
            assert r["attrs"]["seed"] == run.seed == r["summary"]["stratum.seed"]
            assert r["summary"]["stages.equilibrium_cached"]  # read from its packing's task
    with open(paths["table"]) as f:
        table = list(csv.DictReader(f))
    with open(paths["ensemble"]) as f:
        ensemble = list(csv.DictReader(f))
    assert len(table) == 6 and len(ensemble) == 2
    head = list(table[0])
    assert head[:10] == ["key", "model", "height", "seed", "a_z_peak_g", "t_az_peak",
                         "a_x_peak_g", "t_ax_peak", "u_z_max", "u_x_final"]
    assert {"git_commit", "threads", "cpu", "rockimpact_version"} <= set(head)
    assert {r["threads"] for r in table} == {str(outcome.threads_per_worker)}
    for point in ensemble:
        assert int(point["n"]) == 2 and ";" not in point["made_by"]
        for name in OUTPUTS:
            values = [float(r[name]) for r in table
                      if r["model"] == "dem-fe" and r["height"] == point["height"]]
            bimpam = [float(r[name]) for r in table
                      if r["model"] == "bimpam" and r["height"] == point["height"]]
            assert len(values) == 2 and len(bimpam) == 1
            half = t.ppf(0.975, 1) * np.std(values, ddof=1) / math.sqrt(2)
            assert float(point[f"{name}_mean"]) == pytest.approx(np.mean(values), rel=1e-12)
            assert float(point[f"{name}_std"]) == pytest.approx(np.std(values, ddof=1),
                                                                rel=1e-12)
            assert float(point[f"{name}_ci95"]) == pytest.approx(half, rel=1e-12)
            assert int(point[f"{name}_n"]) == 2
            assert float(point[f"bimpam_{name}"]) == bimpam[0]
        assert float(point["a_z_peak_g_mean"]) > 5  # an impact, not zeros
    assert [p.rsplit("/", 1)[1] for p in paths["figures"]] == ["height.png"]


def test_a_rerun_skips_what_is_done_and_redoes_a_lost_run_bit_for_bit(small_campaign):
    from rockimpact.io.results import read_summary

    c, folder, _ = small_campaign
    out = folder / "out"
    lost = next(r for r in c.runs() if r.model == "dem-fe" and r.seed == 2)
    path = out / "runs" / f"{lost.key}.h5"
    before = read_summary(path)[0]
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.h5") if p != path}
    path.unlink()
    again = execute(c, out, workers=2, progress=False, say=lambda text: None)
    assert again.ran == [lost.key] and len(again.done) == 5 and not again.pluviated
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.h5")
            if p != path} == kept
    after = read_summary(path)[0]
    for key in ("a_z_peak_g", "u_z_max", "e_z", "t_az_peak", "energy_error"):
        assert after[key] == before[key], key  # the same packing, threads and code
    nothing = execute(c, out, workers=2, progress=False, say=lambda text: None)
    assert not nothing.ran and len(nothing.done) == 6 and nothing.workers == 0  # no cluster


def test_report_rebuilds_the_tables_from_the_runs_on_disk(small_campaign, capsys):
    from rockimpact.cli import main

    c, folder, _ = small_campaign
    out = folder / "out"
    report(c, out)
    table = (out / "campaign.csv").read_text()
    (out / "campaign.csv").unlink()
    (out / "ensemble.csv").unlink()
    assert main(["campaign", str(folder / "heights.toml"), "--out", str(out), "--report",
                 "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["finished"] == 6 and summary["missing"] == 0 and "ran" not in summary
    assert (out / "campaign.csv").read_text() == table


def test_a_task_that_died_goes_on_from_its_checkpoint(small_campaign):
    """A checkpoint left in stage iii by a run of one thread (as a worker has) and no run
    file: the rerun goes on from it, to the summary the uninterrupted run gave."""
    from rockimpact.io.checkpoint import Checkpoints
    from rockimpact.io.results import read_summary
    from rockimpact.parallel import at_most
    from rockimpact.scenes import impact as im

    c, folder, outcome = small_campaign
    out = folder / "out"
    run = next(r for r in c.runs() if r.model == "dem-fe" and r.seed == 1)
    path = out / "runs" / f"{run.key}.h5"
    before = read_summary(path)[0]
    checkpoint = out / "checkpoints" / f"{run.key}.h5"
    with at_most(outcome.threads_per_worker):  # the worker's threads; stage iii run again
        im.prepare(run.scene, checkpoints=Checkpoints(checkpoint, 0.004),
                   reuse_equilibrium=False)
    path.unlink()
    resumed = Campaign.from_toml(folder / "heights.toml")
    resumed.checkpoint_every = 0.005
    again = execute(resumed, out, workers=2, progress=False, say=lambda text: None)
    assert again.ran == [run.key] and again.restarted[run.key] > 0
    after = read_summary(path)[0]
    assert after["restarted_at_step"] == again.restarted[run.key]
    for key in ("a_z_peak_g", "u_z_max", "e_z", "t_az_peak", "energy_error"):
        assert after[key] == before[key], key
    assert not checkpoint.exists()  # spent once the run is whole


def test_a_campaign_runs_on_an_existing_cluster_given_its_address(tmp_path):
    """--scheduler: the runs go to the cluster at that address (here a local one of a
    single worker, BIMPAM only)."""
    import logging

    from distributed import LocalCluster

    c = Campaign.from_dict({"scale": "demo", "models": ["bimpam"],
                            "sweep": {"height": [4.9, 10.0], "theta0": [0, 30]}})
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        outcome = execute(c, tmp_path, scheduler=cluster.scheduler_address, progress=False,
                          say=lambda text: None)
    assert outcome.scheduler == cluster.scheduler_address and outcome.workers == 1
    assert sorted(outcome.ran) == sorted(r.key for r in c.runs()) and not outcome.failed
    gathered, _ = report(c, tmp_path)
    peaks = {(r["height"], r["theta0"]): r["bimpam_a_z_peak_g"] for r in gathered.ensemble}
    assert len(peaks) == 4 and peaks[(10.0, 0.0)] > peaks[(4.9, 0.0)] > 0  # harder from higher


def test_a_run_that_fails_is_named_and_the_command_says_so(tmp_path, monkeypatch, capsys):
    """A stratum cache that cannot be written (its folder is a file): the stratum task fails
    (after its retry), the run that needs it is reported failed with its point, nothing is
    written under its name, and the command exits with status 1."""
    from rockimpact.cli import main

    (tmp_path / "small.toml").write_text(SMALL_SCENE)
    (tmp_path / "c.toml").write_text('scene = "small.toml"\nmodels = ["dem-fe"]\n'
                                     '[sweep]\nheight = [1.5]\n')
    (tmp_path / "not-a-folder").write_text("")
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(tmp_path / "not-a-folder"))
    code = main(["campaign", str(tmp_path / "c.toml"), "--out", str(tmp_path / "out"),
                 "--json", "--quiet", "--workers", "1"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["finished"] == 0 and summary["missing"] == 1
    (key, error), = summary["failed"].items()
    assert key.startswith("dem-fe-") and "not-a-folder" in error
    assert not list((tmp_path / "out" / "runs").glob("*.h5"))


def test_workers_use_their_share_of_the_cores_when_the_command_imported_numba_first(tmp_path):
    """The command's own module imports Numba, and so does every worker it spawns (Python
    re-imports the main module) before the worker's environment is set: the tasks must still
    run with cores / workers threads."""
    import subprocess
    import sys

    import h5py

    from rockimpact.parallel import available_cores

    (tmp_path / "c.toml").write_text('scale = "demo"\nmodels = ["bimpam"]\n'
                                     '[sweep]\nheight = [4.9, 10.0]\n')
    done = subprocess.run([sys.executable, "-m", "rockimpact.cli", "campaign",
                           str(tmp_path / "c.toml"), "--out", str(tmp_path / "out"), "--quiet",
                           "--workers", "2"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    files = sorted((tmp_path / "out" / "runs").glob("*.h5"))
    assert len(files) == 2
    for path in files:
        with h5py.File(path, "r") as f:
            assert f.attrs["threads"] == max(1, available_cores() // 2)


def test_the_histories_follow_each_run_and_average_the_packings(small_campaign):
    """A run's history peaks where its summary says (the same samples), and a point's mean
    history is the packings' mean at every instant they share."""
    from rockimpact.campaign import histories, run_key
    from rockimpact.campaign.histories import block_histories
    from rockimpact.io.results import read_results

    c, folder, _ = small_campaign
    out = folder / "out"
    rows = histories(c, out)
    for runs in c.ensembles():
        files = [read_results(out / "runs" / f"{r.key}.h5") for r in runs]
        curves = [block_histories(f["block"], dem=True) for f in files]
        for f, (t, h) in zip(files, curves):
            assert h["a_z_g"].max() == pytest.approx(f["summary"]["a_z_peak_g"], rel=1e-12)
            assert h["u_z"].max() == pytest.approx(f["summary"]["u_z_max"], rel=1e-3)
            assert t[0] == pytest.approx(f["summary"]["dt"], rel=1e-9)
        point = [r for r in rows if r["height"] == runs[0].point["height"]]
        shared = min(t[-1] for t, _ in curves)
        for row in point[1: len(point) // 2]:
            if row["t"] > shared:
                break
            values = [np.interp(row["t"], t, h["u_z"]) for t, h in curves]
            assert row["u_z_n"] == 2
            assert row["u_z_mean"] == pytest.approx(np.mean(values), rel=1e-12, abs=1e-15)
        assert point[0]["t"] == 0.0 and point[0]["u_z_n"] == 0  # before the first step
        assert point[0]["bimpam_v_z"] < 0  # BIMPAM's block starts moving down
        bimpam = read_results(out / "runs" / f"{run_key('bimpam', runs[0].scene)}.h5")
        u_beside = np.nanmax([r["bimpam_u_z"] for r in point])
        assert u_beside == pytest.approx(bimpam["summary"]["u_z_max"], rel=2e-3)


@pytest.mark.parametrize("path", sorted(
    (Path(__file__).parents[1] / "examples" / "paper").glob("*.toml")), ids=lambda p: p.stem)
def test_each_paper_campaign_file_runs_at_smoke_size(path, tmp_path, stratum_cache):
    """The file's last point that fits and its first packing on the 1 m stratum (its own keys kept; 5 ms of
    stage iii, 10 ms of impact), DEM-FE and BIMPAM, in this process: the file cannot
    rot."""
    import tomllib

    from rockimpact.campaign import tasks

    data = tomllib.loads(path.read_text())
    small = {**tomllib.loads(SMALL_SCENE), "equilibrium_time": 0.005, "max_time": 0.01}
    data.pop("scale", None)
    data["set"] = {**{k: v for k, v in small.items() if k not in data.get("sweep", {})},
                   **data.get("set", {})}
    if data["set"].get("contact") == "hertz":  # softer grains: their stratum rains in seconds
        data["set"].setdefault("grain_shear_modulus", "1 GPa")
    data.pop("packings", None)
    data["seeds"] = data.get("seeds", [1])[:1]
    # the last point the 1 m stratum holds (the largest inclination, height, friction; not
    # Cu = 2, whose grains need a deeper box)
    sweep = data.pop("sweep", {})
    for k in reversed(range(max([len(v) for v in sweep.values()], default=1))):
        data["point"] = [{key: values[min(k, len(values) - 1)]
                          for key, values in sweep.items()}]
        try:
            c = Campaign.from_dict(data)
            break
        except ParameterError:
            continue
    assert len(c.runs()) == 2
    for run in c.runs():
        tasks.run(run, str(tmp_path), str(stratum_cache))
    gathered, paths = report(c, tmp_path)
    assert len(gathered.rows) == 2 and gathered.ensemble[0]["a_z_peak_g_mean"] > 1
    with open(paths["histories"]) as f:
        rows = list(csv.DictReader(f))
    assert rows and float(rows[-1]["t"]) > 0.005 and "bimpam_u_x" in rows[0]
    assert ("field" in paths) == ("field_every" in data["set"])
    if "field_every" in data["set"]:  # the velocity field, cell by cell, from 5 ms on
        with open(paths["field"]) as f:
            field = list(csv.DictReader(f))
        assert {float(r["t"]) for r in field} >= {0.005}
        assert any(float(r["vz_n"]) == 1 for r in field)


def test_the_spheres_histories_average_the_packings(small_campaign):
    """probes.csv: each sphere's quantity is the packings' mean at every instant they share,
    timed from the launch."""
    from rockimpact.campaign.histories import probe_histories, probe_table
    from rockimpact.io.results import read_results

    c, folder, _ = small_campaign
    out = folder / "out"
    rows = probe_table(c, out)
    for runs in c.ensembles():
        files = [read_results(out / "runs" / f"{r.key}.h5") for r in runs]
        curves = [probe_histories(f["block"], f["probes"]) for f in files]
        assert all(0 < t[0] < 2e-3 for t, _ in curves)  # the first sample, 20 steps in
        point = [r for r in rows if r["height"] == runs[0].point["height"]]
        shared = [r for r in point if r["coordination_0_n"] == len(curves)]
        assert shared
        for row in shared:
            values = [np.interp(row["t"], t, h["coordination_0"]) for t, h in curves]
            assert row["coordination_0_mean"] == pytest.approx(np.mean(values), rel=1e-12)


def test_the_velocity_field_averages_the_packings_cell_by_cell(small_campaign):
    """field.csv: each cell's velocity is the mean of the packings' at the same nominal
    instant (a multiple of field_every from the launch), the block's centre theirs too."""
    from rockimpact.campaign.field import field_table
    from rockimpact.campaign.histories import launch_time
    from rockimpact.io.results import read_results

    c, folder, _ = small_campaign
    out = folder / "out"
    rows = field_table(c, out)
    assert rows and {r["t"] for r in rows} >= {0.005, 0.01}
    for runs in c.ensembles():
        files = [read_results(out / "runs" / f"{r.key}.h5") for r in runs]
        point = [r for r in rows if r["height"] == runs[0].point["height"] and r["t"] == 0.005]
        for row in point:
            values, blocks = [], []
            for f in files:
                field, block = f["field"], f["block"]
                when = np.round((field["t"] - launch_time(block)) / 0.005) == 1
                cell = when & (field["x"] == row["x"]) & (field["z"] == row["z"])
                assert cell.sum() == 1
                values.append(field["vz"][cell][0])
                blocks.append(np.interp(field["t"][cell][0], block["t"], block["z"]))
            finite = [v for v in values if np.isfinite(v)]
            assert row["vz_n"] == len(finite)
            if finite:
                assert row["vz_mean"] == pytest.approx(np.mean(finite), rel=1e-12)
            assert row["block_z"] == pytest.approx(np.mean(blocks), rel=1e-12)
        assert any(r["vz_n"] == 2 for r in point)


_THREADS_PROBE = """
import json, sys
from rockimpact.cli import main  # noqa: F401 - as the console script: Numba imported first


def probe():
    import os

    import numba
    import numpy as np

    from rockimpact.parallel import at_most

    with at_most(1):  # launches the threads

        @numba.njit(parallel=True)
        def total(x):  # not in any cache: compiled here, after the launch
            s = 0.0
            for i in numba.prange(x.shape[0]):
                s += x[i]
            return s

        assert total(np.ones(10)) == 10.0
    return [os.environ["NUMBA_NUM_THREADS"], numba.config.NUMBA_NUM_THREADS,
            numba.get_num_threads()]


if __name__ == "__main__":
    from rockimpact.campaign.engine import Outcome, _client
    from rockimpact.parallel import available_cores

    cores = available_cores()
    with _client(None, None, cores, sys.argv[1], Outcome(), print) as client:
        print(json.dumps([client.submit(probe, pure=False).result() for _ in range(2)]))
"""


def test_local_workers_launch_the_threads_their_environment_gives_and_compile(tmp_path):
    """A local worker is spawned before it gets the cluster's environment, and imports the
    client's main module first: from the command line, Numba with it. Its threads are
    still launched as the environment says (one per worker here: as many workers as
    cores), and a kernel compiled after the launch (a fresh clone's) runs, instead of
    stopping the task ("Cannot set NUMBA_NUM_THREADS to a different value once the
    threads have been launched")."""
    import os
    import subprocess
    import sys

    from rockimpact.parallel import available_cores

    cores = available_cores()
    if cores < 2:
        pytest.skip("one core: a worker's threads are the machine's")
    script = tmp_path / "probe.py"
    script.write_text(_THREADS_PROBE)
    # the client's own Numba as the machine's (not the worker's 1)
    env = {**os.environ, "NUMBA_NUM_THREADS": str(cores)}
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "cache")], env=env,
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [["1", 1, 1]] * 2


def test_a_campaign_stopped_by_sigterm_stops_as_by_ctrl_c(small_campaign, stratum_cache,
                                                          tmp_path):
    """``kill`` (SIGTERM, a batch system's time limit; a campaign started in the background
    ignores SIGINT) stops a campaign as Ctrl-C does: its tasks cancelled, the cluster closed,
    exit status 130 and the message that every finished run is kept."""
    import os
    import signal
    import subprocess
    import sys
    import time

    c, folder, _ = small_campaign
    (tmp_path / "long.toml").write_text(
        f'scene = "{folder / "small.toml"}"\npackings = 1\n'
        '[set]\nequilibrium_time = "2 s"\n')  # a stage iii of minutes: under way when stopped
    env = {**os.environ, "ROCKIMPACT_CACHE": str(stratum_cache)}
    command = "import sys; from rockimpact.cli import main; sys.exit(main())"
    run = subprocess.Popen([sys.executable, "-c", command, "campaign",
                            str(tmp_path / "long.toml"), "--out", str(tmp_path / "out")],
                           env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                           text=True, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob("out/logs/*.log")) and time.monotonic() < deadline:
            time.sleep(0.5)  # the run's log: the cluster is up and the task started
        time.sleep(2.0)
        run.send_signal(signal.SIGTERM)
        _, err = run.communicate(timeout=120)
    finally:
        run.kill()
    assert run.returncode == 130, err[-2000:]
    assert "campaign: interrupted; every finished run is kept" in err
