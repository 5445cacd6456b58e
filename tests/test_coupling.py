"""DEM-far-field coupling: the interface walls, power balance, the coupled energy ledger,
both far-field backends, and the impact scene's input checks."""

import math

import numpy as np
import pytest

from rockimpact import ElasticMaterial, LinearCoulomb, ParameterError, ParticleState, Simulation
from rockimpact.coupling import WallZoneCoupler
from rockimpact.dem.block import sphere_block
from rockimpact.farfield.absorbing import LysmerKuhlemeyer
from rockimpact.farfield.mesh import ABSORBING_FACES, build_far_field_mesh
from rockimpact.farfield.solver import ElasticFD, ElasticFE

from helpers import SMALL_SCENE

FAR_FIELDS = {"fe": ElasticFE, "fd": ElasticFD}

B, DEPTH, H = 1.0, 0.5, 0.25
BLOCK_MASS, V0 = 40.0, np.array([1.0, 0.0, -5.0])


def _small_scene(scheme="fe", friction=0.0, restitution=1.0, absorbing=False, subcycle=1,
                 until=0.06):
    """Three layers of 0.1 m grains on the interface of a one-element-thick far field, hit
    by a 40 kg sphere at 5.1 m/s; run for ``until`` [s]."""
    mesh = build_far_field_mesh(B, DEPTH, H, thickness=H)
    ff = FAR_FIELDS[scheme](mesh, ElasticMaterial(20e6, 0.25, 1700.0),
                            absorber=LysmerKuhlemeyer() if absorbing else None)
    if not absorbing:
        for face in ABSORBING_FACES:
            ff.fix(face)
    coupler = WallZoneCoupler(ff, subcycle=subcycle)
    g = np.arange(9) * 0.105 + 0.08 - 0.5 * B
    z = np.arange(3) * 0.101 + 0.0505 - DEPTH
    x = np.stack(np.meshgrid(g, g, z, indexing="ij"), -1).reshape(-1, 3)
    grains = ParticleState.spheres(x, 0.05, 2690.0, rotation=False)
    law = LinearCoulomb(kn_over_d=90e6, friction=friction, restitution=restitution)
    block = sphere_block(0.15, BLOCK_MASS, (0.0, 0.0, z[-1] + 0.2 + 1e-3), V0)
    sim = Simulation(grains, law, block=block, farfield=ff, coupler=coupler, safety=0.2,
                     max_initial_overlap=0.02)
    return sim, coupler


def _e_kin0():
    return 0.5 * BLOCK_MASS * float(V0 @ V0)


def test_interface_walls_cover_the_dem_box_and_face_the_grains():
    mesh = build_far_field_mesh(B, DEPTH, H, thickness=H)
    nodes, tris = mesh.interface_triangles()
    x = mesh.mesh.p.T[nodes]
    cross = np.cross(x[tris[:, 1]] - x[tris[:, 0]], x[tris[:, 2]] - x[tris[:, 0]])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    assert area.sum() == pytest.approx(B * B + 4 * B * DEPTH)  # bottom and four sides
    centre = x[tris].mean(axis=1)
    inward = np.array([0.0, 0.0, -0.5 * DEPTH]) - centre  # towards the box's middle
    assert np.all(np.einsum("kd,kd->k", cross, inward) > 0)


class _Recording(WallZoneCoupler):
    """Keeps, each step, the grains' power from the facet kernel and the power that the
    sent nodal forces deliver at the velocities the grains saw."""

    def advance(self, dt):
        self.pairs = getattr(self, "pairs", [])
        sent = -float(np.sum(self.wall.vertex_force * self.wall.vertex_velocity))
        self.pairs.append((self.wall.power, sent))
        super().advance(dt)


def test_power_sent_equals_power_received_each_step_and_the_works_cancel():
    mesh = build_far_field_mesh(B, DEPTH, H, thickness=H)
    ff = FAR_FIELDS["fe"](mesh, ElasticMaterial(20e6, 0.25, 1700.0))
    for face in ABSORBING_FACES:
        ff.fix(face)
    coupler = _Recording(ff)
    sim0, _ = _small_scene()
    sim = Simulation(sim0.particles.copy(), sim0.law, block=sphere_block(
        0.15, BLOCK_MASS, sim0.block.position.copy(), V0), farfield=ff, coupler=coupler,
        safety=0.2, max_initial_overlap=0.02)
    sim.run(until=0.03)
    pairs = np.array(coupler.pairs)
    scale = np.abs(pairs).max()
    assert scale > 0
    assert np.abs(pairs[:, 0] - pairs[:, 1]).max() < 1e-12 * scale
    e = sim.coupled_energy()
    # work of the walls on the grains and of the grains on the far field: equal and
    # opposite, up to the half step by which their trapezoids are staggered
    assert abs(e.interface_dem + e.interface_far_field) < 5e-3 * abs(e.interface_dem)
    assert abs(e.interface_dem) > 0.05 * _e_kin0()


def test_coupled_energy_is_conserved_without_friction_or_dashpots():
    sim, _ = _small_scene()
    start = sim.coupled_energy().total
    sim.run(until=0.06)
    e = sim.coupled_energy()
    assert e.far_field_kinetic + e.far_field_strain > 0.05 * _e_kin0()  # the far field took part
    assert abs(e.total - start) < 5e-3 * _e_kin0()


@pytest.mark.parametrize("subcycle", [1, 4])
def test_coupled_ledger_closes_with_friction_and_dashpots(subcycle):
    sim, _ = _small_scene(friction=0.35, restitution=0.5, absorbing=True, subcycle=subcycle)
    start = sim.coupled_energy().total
    sim.run(until=0.06)
    e = sim.coupled_energy()
    assert e.radiated > 0.05 * _e_kin0() and e.friction > 0
    assert abs(e.total - start) < 2e-2 * _e_kin0()


def test_fe_and_fd_far_fields_give_the_same_block_response():
    """The two backends differ in their element operator only. Here the far field (one
    element, 20 MPa) carries most of the compliance, the severest case for their difference:
    the block's penetration agrees within 10 % (6.4 % measured; on the demo scene, where the
    grains carry it, see docs/impact.rst)."""
    out = {}
    for scheme in ("fe", "fd"):
        sim, _ = _small_scene(scheme=scheme)
        lowest = math.inf
        for _ in range(30):
            sim.run(until=sim.time + 0.002)
            lowest = min(lowest, sim.block.position[2])
        out[scheme] = (lowest, sim.block.velocity[2])
    z0 = _small_scene()[0].block.position[2]
    assert (z0 - out["fd"][0]) == pytest.approx(z0 - out["fe"][0], rel=0.1)
    assert out["fd"][1] > 0 and out["fe"][1] > 0  # both rebound


def test_a_rigid_far_field_is_the_fixed_box():
    """The rigid backend, coupled like the elastic ones, is the DEM box's five fixed walls:
    the block and the grains move as with fixed planes there (to round-off), no work
    crosses the interface, and the grains' ledger closes."""
    from rockimpact.dem.walls import box_planes
    from rockimpact.farfield import RigidFarField

    mesh = build_far_field_mesh(B, DEPTH, H, thickness=H)
    sims = []
    for walls in ("planes", "rigid"):
        reference, _ = _small_scene(friction=0.35)
        grains, block = reference.particles.copy(), sphere_block(
            0.15, BLOCK_MASS, reference.block.position.copy(), V0)
        if walls == "planes":
            sim = Simulation(grains, reference.law, block=block, safety=0.2,
                             planes=box_planes((-B / 2, -B / 2, -DEPTH), (B / 2, B / 2, 10.0)),
                             max_initial_overlap=0.02)
        else:
            sim = Simulation(grains, reference.law, block=block, safety=0.2,
                             coupler=WallZoneCoupler(RigidFarField(mesh)),
                             max_initial_overlap=0.02)
        sim.run(until=0.03)
        sims.append(sim)
    planes, rigid = sims
    assert planes.dt == rigid.dt
    assert rigid.block.position == pytest.approx(planes.block.position, rel=1e-6, abs=1e-9)
    assert rigid.block.velocity == pytest.approx(planes.block.velocity, rel=1e-6, abs=1e-9)
    assert rigid.coupler.work_sent == 0.0 and abs(rigid.energy().error) < 5e-3 * _e_kin0()


def test_subcycle_must_be_a_whole_number():
    mesh = build_far_field_mesh(B, DEPTH, H, thickness=H)
    ff = FAR_FIELDS["fe"](mesh, ElasticMaterial(20e6, 0.25, 1700.0))
    with pytest.raises(ParameterError, match=r"subcycle must be a whole number"):
        WallZoneCoupler(ff, subcycle=0)


def test_impact_scene_files_and_bad_input(tmp_path):
    from rockimpact.scenes.impact import ImpactScene

    scene = ImpactScene(theta0=math.radians(30.0))
    path = tmp_path / "s.toml"
    path.write_text(scene.to_toml())
    assert "theta0 = 30" in path.read_text()
    again = ImpactScene.from_toml(path)
    assert again == scene
    (tmp_path / "bad.toml").write_text("height = 4.9\nblock_radus = 0.45\n")
    with pytest.raises(ParameterError, match=r"unknown scene key\(s\) \['block_radus'\]"):
        ImpactScene.from_toml(tmp_path / "bad.toml")
    # (scene-file keys, as from_dict reads them; theta0 in degrees)
    for key, value, message in (
            ("dem_width", 0.8, r"wider than the DEM box \(dem_width 0.8 m\)"),
            ("thickness", 0.25, r"thinner than one element \(element_size 0.5 m\)"),
            ("height", -1.0, r"height must be positive.*\[m\]"),
            ("farfield", "bem", r"farfield must be one of \['fe', 'fd', 'rigid'.*\], got 'bem'"),
            ("element_size", 0.3, r"element_size 0.3 m must divide dem_width 4 \[m\]"),
            ("restitution", 1.5, r"restitution must lie in \[0.0, 1.0\], got 1.5"),
            ("scale", "huge", r"scale must be one of \['appendix-b', 'demo', 'paper'\]"),
            ("height", "4.9 s", r"height = '4.9 s' is not in units of m"),
            ("theta0", "steep", r"theta0 = 'steep' is neither a number nor a value with a unit"
                                r".*its unit is deg"),
            ("seed", "1 m", r"seed must be a whole number \[-\], got '1 m'"),
            ("seed", 1.5, r"seed must be a whole number \[-\], got 1.5"),
            ("subcycle", True, r"subcycle must be a whole number"),
            ("sample_every", 0, r"sample_every must be positive.*\[steps\]"),
            ("poisson", 0.6, r"poisson must lie in"),
            ("farfield", 3, r"farfield must be text, got 3")):
        with pytest.raises(ParameterError, match=message):
            ImpactScene.from_dict({key: value})
    (tmp_path / "broken.toml").write_text("height =\n")
    with pytest.raises(ParameterError, match=r"broken.toml is not valid TOML.*line 1"):
        ImpactScene.from_toml(tmp_path / "broken.toml")
    # whole numbers for numbers are stored as floats: the stratum cache key stays the same
    assert ImpactScene.from_dict({"dem_width": 4, "seed": np.int64(1)}) == ImpactScene()
    assert type(ImpactScene.from_dict({"dem_width": 4}).dem_width) is float
    demo = ImpactScene.from_dict({"scale": "demo", "theta0": 20.0})
    assert demo.dem_width == 2.0 and demo.theta0 == pytest.approx(math.radians(20.0))
    # values with units, converted to the key's (SI; degrees for theta0 in files)
    with_units = ImpactScene.from_dict({"scale": "demo", "height": "490 cm", "theta0": "20 deg",
                                        "d50": "90 mm", "young": "0.1 GPa",
                                        "farfield_density": "1.72 t/m3", "max_time": "120 ms"})
    assert with_units == demo
    radians = ImpactScene.from_dict({"scale": "demo", "theta0": "0.349065850398866 rad"})
    assert radians.theta0 == pytest.approx(demo.theta0, rel=1e-12)


@pytest.fixture(scope="module")
def small_impact(tmp_path_factory, stratum_cache):
    """The impact command on a 1 m x 1 m x 0.5 m stratum of the paper's grains (about 600)
    in a 0.5 m far field, a 60 kg block from 1 m at 20 degrees."""
    import json
    import os

    from rockimpact.cli import main

    folder = tmp_path_factory.mktemp("impact")
    old = os.environ.get("ROCKIMPACT_CACHE")
    os.environ["ROCKIMPACT_CACHE"] = str(stratum_cache)
    (folder / "scene.toml").write_text(SMALL_SCENE)
    out = {}
    try:
        for ff in ("fe", "rigid"):
            import contextlib
            import io

            buffer = io.StringIO()
            paraview = ["--paraview"] if ff == "fe" else []
            with contextlib.redirect_stdout(buffer):
                code = main(["impact", str(folder / "scene.toml"), "--farfield", ff, "--json",
                             "--quiet", "--out", str(folder / ff)] + paraview)
            out[ff] = (code, json.loads(buffer.getvalue()))
        # the same stratum again, read from a packing file as 'rockimpact stratum --out'
        # writes it
        from rockimpact.io.packings import save_packing
        from rockimpact.scenes import impact as im

        own = im.pluviated_stratum(im.ImpactScene.from_toml(folder / "scene.toml"))
        save_packing(folder / "packing.h5", own.packing, own.parameters, own.report, own.seed)
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            code = main(["impact", str(folder / "scene.toml"), "--stratum",
                         str(folder / "packing.h5"), "--json", "--quiet", "--out",
                         str(folder / "file")])
        out["file"] = (code, json.loads(buffer.getvalue()))
    finally:
        if old is None:
            os.environ.pop("ROCKIMPACT_CACHE")
        else:
            os.environ["ROCKIMPACT_CACHE"] = old
    return folder, out


def test_impact_command_writes_results_figures_and_closes_its_ledger(small_impact):
    from rockimpact.io.results import read_results

    folder, out = small_impact
    code, s = out["fe"]
    assert code == 0
    keys = {"a_z_peak_g", "t_az_peak", "a_x_peak_g", "u_z_max", "e_z", "e_x", "contact_duration",
            "energy_error", "n_grains", "steps", "seconds", "bimpam", "stratum_p_wave_speed"}
    assert keys <= s.keys() and s["farfield"] == "fe"
    assert s["quality"] == "custom" and s["quality_error"] is None  # no preset's settings
    assert s["fast_skin"] == 2.0 and s["rebuilds"] > 0  # the fast grains' own skins, on
    assert s["a_z_peak_g"] > 5 and s["u_z_max"] > 0.005 and s["a_x_peak_g"] > 0
    assert abs(s["energy_error"]) < 0.02
    r = read_results(folder / "fe" / "impact.h5")
    assert {"block", "energy", "probes", "bimpam"} <= r.keys()
    # the steps reported are the impact's (the block is sampled every step), not stage iii's
    assert len(r["block"]["t"]) == s["steps"]
    assert s["impact_time"] == pytest.approx(r["block"]["t"][-1] - r["block"]["t"][0], rel=0.05)
    assert r["scene"]["theta0"] == pytest.approx(math.radians(20.0)) and r["attrs"]["seed"] == 1
    energy = r["energy"]
    assert energy["radiated"][-1] > 0  # the far field's dashpots took energy away
    for name in ("impact_block.png", "impact_energy.png", "scene.toml"):
        assert (folder / "fe" / name).exists()


def test_an_impact_stopped_at_max_time_while_touched_says_so(small_impact, stratum_cache,
                                                             tmp_path, monkeypatch, capsys):
    """The summary's left_the_grains says whether the block had left the grains when the
    run stopped: true where it stopped before max_time (by the rebound), false where
    max_time came first (2 ms of impact here), and then the command says that u_z,max is
    the deepest point of the whole run."""
    import contextlib
    import io
    import json

    from rockimpact.cli import main

    folder, out = small_impact
    _, s = out["fe"]
    assert s["left_the_grains"] == (s["impact_time"] < 0.03 - 1e-9)
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    (tmp_path / "scene.toml").write_text(SMALL_SCENE.replace("max_time = 0.03",
                                                             "max_time = 0.002"))
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(["impact", str(tmp_path / "scene.toml"), "--json", "--quiet", "--out",
                     str(tmp_path / "short")]) == 0
    short = json.loads(buffer.getvalue())
    assert short["left_the_grains"] is False and short["impact_time"] == pytest.approx(0.002,
                                                                                      rel=0.05)
    assert ("the block still touched the grains at max_time (2 ms of impact): u_z,max is the "
            "deepest point of the whole run") in capsys.readouterr().err


def test_a_run_file_holds_its_provenance_units_and_a_scene_that_round_trips(small_impact,
                                                                           stratum_cache):
    """impact.h5 names the commit, Python, CPU and the stratum's cache key, gives the unit
    of every summary entry, and holds the scene file that rebuilds the scene."""
    import tomllib

    from rockimpact.io.results import read_results
    from rockimpact.scenes import impact as im

    folder, out = small_impact
    r = read_results(folder / "fe" / "impact.h5")
    attrs = r["attrs"]
    assert attrs["git_commit"] and attrs["python_version"].count(".") == 2
    assert attrs["cpu"] and attrs["numba_version"]
    rebuilt = im.ImpactScene.from_dict(tomllib.loads(attrs["scene_file"]))
    assert rebuilt == im.ImpactScene.from_toml(folder / "fe" / "scene.toml")
    assert rebuilt.theta0 == pytest.approx(r["scene"]["theta0"], rel=1e-12)
    assert r["scene_units"]["theta0"] == "rad" and r["scene_units"]["height"] == "m"
    units = r["summary_units"]
    assert units["a_z_peak_g"] == "g" and units["u_z_max"] == "m"
    assert units["energy.friction"] == "J" and units["stratum.d50"] == "m"
    assert "?" not in units.values(), [k for k, u in units.items() if u == "?"]
    key = r["summary"]["stratum.cache_key"]
    assert r["summary"]["stratum.source"] in ("cache", "pluviated")  # the first use pluviates
    assert (stratum_cache / f"{key}.h5").exists()


def test_impact_of_a_packing_file_is_the_impact_of_the_same_stratum(small_impact, tmp_path,
                                                                     capsys):
    """``impact --stratum FILE`` with the scene's own packing gives its run bit for bit; a
    packing that does not fill the scene's DEM box is refused by name before any work."""
    from rockimpact.cli import main
    from rockimpact.io.results import read_results

    folder, out = small_impact
    (code, file_run), (_, own_run) = out["file"], out["fe"]
    assert code == 0 and file_run["a_z_peak_g"] == own_run["a_z_peak_g"]
    assert file_run["u_z_max"] == own_run["u_z_max"]
    summary = read_results(folder / "file" / "impact.h5")["summary"]
    assert summary["stratum.source"] == str(folder / "packing.h5")
    wide = tmp_path / "wide.toml"
    wide.write_text((folder / "scene.toml").read_text().replace("dem_width = 1.0",
                                                                 "dem_width = 2.0"))
    assert main(["impact", str(wide), "--stratum", str(folder / "packing.h5"),
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "holds a packing of 1 x 1 x 0.5 m; the scene's DEM box is 2 x 2 x 0.5 m" in err
    assert not (tmp_path / "run").exists()
    assert main(["impact", str(wide), "--stratum", str(tmp_path / "none.h5")]) == 2
    assert "--stratum" in capsys.readouterr().err


def test_impact_paraview_output_is_readable(small_impact):
    """--paraview: grain and force frames indexed by PVD files, and the far field's XDMF
    series whose last displacement frame is the far field's at the end of the run."""
    import meshio

    from rockimpact.io.results import read_results

    folder, out = small_impact
    pv = folder / "fe" / "paraview"
    frames = sorted(pv.glob("grains_*.vtu"))
    n_grains = out["fe"][1]["n_grains"]
    assert len(frames) >= 5 and (pv / "grains.pvd").exists() and (pv / "forces.pvd").exists()
    grains = meshio.read(frames[-1])
    assert grains.points.shape == (n_grains, 3) and grains.point_data["speed"].max() > 0
    force_frames = sorted(pv.glob("forces_*.vtu"))
    # the settled bed before the hit holds more than one contact per grain (coordination 4
    # in this small box, its walls included); the last frame, the stratum thrown up after
    # the rebound, fewer but some
    first, last = (meshio.read(force_frames[k]).cells[0].data for k in (0, -1))
    assert first.shape[1] == 2 and len(first) > 1.5 * n_grains and len(last) > 0
    series = sorted(pv.glob("farfield_*.xdmf"))
    n_frames = 0
    for name in series:
        with meshio.xdmf.TimeSeriesReader(str(name)) as reader:
            reader.read_points_cells()
            n_frames += reader.num_steps
            t, data, _ = reader.read_data(reader.num_steps - 1)
    # on the grains' clock, spanning the impact, and the far field moved under it
    assert n_frames == len(frames)
    block_t = read_results(folder / "fe" / "impact.h5")["block"]["t"]
    assert block_t[-1] - 2.5e-3 <= t <= block_t[-1]
    assert np.abs(data["velocity"]).max() > 0 and np.all(np.isfinite(data["displacement"]))


def test_rigid_far_field_radiates_nothing(small_impact):
    from rockimpact.io.results import read_results

    folder, out = small_impact
    code, s = out["rigid"]
    assert code == 0 and s["farfield"] == "rigid"
    energy = read_results(folder / "rigid" / "impact.h5")["energy"]
    assert np.all(energy["radiated"] == 0) and abs(s["energy_error"]) < 0.02


def test_an_interrupted_impact_keeps_what_it_computed(small_impact, stratum_cache, monkeypatch):
    from rockimpact.roles import Operation
    from rockimpact.scenes import impact as im
    from rockimpact.triggers import At

    import meshio

    from rockimpact.io.paraview import FarFieldWriter
    from rockimpact.triggers import Every

    folder, _ = small_impact
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    # with contact dashpots this time: the scene's restitution is the impact's law
    scene = im.ImpactScene.from_toml(folder / "scene.toml", restitution=0.5)
    prepared = im.prepare(scene)
    assert prepared.sim.law.restitution == 0.5 and prepared.sim.law.friction == 0.35
    writer = FarFieldWriter(folder / "ctrl-c" / "ff.xdmf", prepared.sim.farfield.mesh,
                            Every(steps=10))
    prepared.sim.recorders.append(writer)

    class CtrlC(Operation):
        trigger = At(step=prepared.sim.step + 40)

        def apply(self, sim):
            raise KeyboardInterrupt

    prepared.sim.operations.append(CtrlC())
    result = im.run(scene, prepared=prepared)
    assert result.interrupted and 35 <= len(result.tables["block"]) <= 41
    assert result.report["interrupted"] is True
    # the far field's open XDMF file was closed, so its index holds the frames written
    with meshio.xdmf.TimeSeriesReader(str(writer.series.files[0])) as reader:
        reader.read_points_cells()
        assert reader.num_steps in (3, 4)


def test_the_numpy_backend_reaches_the_far_field(small_impact, stratum_cache, monkeypatch):
    """prepare(backend="numpy") runs the NumPy references of the grains and of the far field
    (the far field used to keep its Numba kernels), and they agree with the Numba run."""
    from rockimpact.dem import reference as dem_reference
    from rockimpact.farfield import reference as farfield_reference
    from rockimpact.scenes import impact as im

    folder, _ = small_impact
    monkeypatch.setenv("ROCKIMPACT_CACHE", str(stratum_cache))
    scene = im.ImpactScene.from_toml(folder / "scene.toml", equilibrium_time=0.002)
    runs = {backend: im.prepare(scene, backend=backend).sim for backend in ("numpy", "numba")}
    plain = runs["numpy"]
    assert plain.farfield.backend == "numpy" and plain.farfield.kernels is farfield_reference
    assert plain.forces.backend == "numpy" and runs["numba"].farfield.backend == "numba"
    assert plain.forces.kernels.pair_forces.func is dem_reference.forces.pair_forces
    u = {b: sim.farfield.node_displacement() for b, sim in runs.items()}
    assert np.abs(u["numpy"]).max() > 0
    assert np.allclose(u["numpy"], u["numba"], rtol=1e-6, atol=1e-9 * np.abs(u["numba"]).max())


@pytest.mark.validation
def test_fe_and_fd_agree_on_the_demo_scene():
    """On the demo scene (12,750 grains, 272 elements), where the grains carry the
    compliance, the two far-field backends give the same block response: a_z,peak within
    3 % and u_z,max within 1 % (measured: 1.2 % and 0.1 %)."""
    from rockimpact.scenes.impact import SCALES, ImpactScene, run

    out = {ff: run(ImpactScene(**SCALES["demo"], farfield=ff)).summary for ff in ("fe", "fd")}
    assert out["fd"].a_z_peak_g == pytest.approx(out["fe"].a_z_peak_g, rel=3e-2)
    assert out["fd"].u_z_max == pytest.approx(out["fe"].u_z_max, rel=1e-2)
    assert abs(out["fd"].energy_error) < 0.02 and abs(out["fe"].energy_error) < 0.02


@pytest.mark.validation
def test_the_impact_wave_front_travels_at_the_measured_p_wave_speed():
    """Demo scene: the first stress change (5 % of its peak) in small spheres on the axis
    under the block, 0.3 to 1.1 m deep, arrives later with depth at the stratum's P-wave
    speed measured by the floor pulse (the fitted front speed within 10 %; measured 199
    against 192 m/s), and at each sphere about when (depth - sphere radius) / c predicts."""
    from rockimpact.measure.recorders import ProbeRecorder
    from rockimpact.scenes import impact as im
    from rockimpact.triggers import At, Every

    prepared = im.prepare(im.ImpactScene(**im.SCALES["demo"]))
    sim = prepared.sim
    surface = sim.block.position[2] - prepared.scene.block_radius
    depths, radius = np.array([0.3, 0.5, 0.7, 0.9, 1.1]), 0.12
    probes = ProbeRecorder([(0.0, 0.0, surface - d) for d in depths], radius, Every(steps=1))
    sim.recorders.append(probes)
    t0 = sim.time
    sim.run(until=At(seconds=t0 + 0.012))
    t = probes.table["t"] - t0
    arrivals = []
    for k in range(len(depths)):
        change = np.abs(probes.table[f"sigma_z_{k}"] - probes.table[f"sigma_z_{k}"][0])
        arrivals.append(t[np.argmax(change > 0.05 * change.max())])
    c = prepared.impedance["stratum_p_wave_speed"]
    front = 1.0 / np.polyfit(depths, arrivals, 1)[0]
    assert front == pytest.approx(c, rel=0.1)
    assert np.abs(np.array(arrivals) - (depths - radius) / c).max() < 0.6e-3
