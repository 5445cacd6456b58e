"""BIMPAM: energy ledger, time-step convergence, contact end, the seed paper's trends,
input errors, batch / impact-law / calibration APIs, and the two backends."""

import json
import math

import numpy as np
import pytest

from rockimpact.errors import ConvergenceError, ParameterError
from rockimpact.macro import (BIMPAM, BIMPAMOptions, BIMPAMParameters, Launch, MacroBlock,
                              calibrate, impact_law)

THETAS = (0.0, 20.0, 40.0, 60.0)


@pytest.fixture(scope="module")
def model():
    return BIMPAM()


@pytest.fixture(scope="module")
def inclined(model):
    """theta0 = 0...60 deg at H = 4.9 m (the seed's inclined campaign)."""
    return [model.solve(Launch(height=4.9, theta0=math.radians(t))).summary for t in THETAS]


#: The backends' agreement (the default step): the kernels stop the implicit update at the
#: newton_tolerance 1e-9 of the scaled residual, the reference solves it to rounding. That
#: iteration error, carried over the steps, is the difference; measured (history: the largest
#: |numba - numpy| over the column's largest |value|; summary: relative) after the p' fix of
#: 2026-12-24: theta0 = 0: 9.4e-10 and 8.3e-10; 20 deg: 3.0e-8 and 1.6e-9; 40 deg: 8.4e-9
#: and 1.7e-9; 60 deg: 7.0e-9 and 3.5e-10; 30 deg with 10 rad/s of spin: 4.0e-8 and 8.7e-10
#: (at dt = 1e-4 s the same or less). With newton_tolerance = 1e-12 the inclined cases agree
#: to 2e-11.
HISTORY_AGREEMENT = 2e-7
SUMMARY_AGREEMENT = 1e-8


@pytest.mark.parametrize("theta, spin", [(0.0, 0.0), (20.0, 0.0), (40.0, 0.0), (60.0, 0.0),
                                         (30.0, 10.0)])
def test_the_backends_agree_on_histories_and_summaries(theta, spin):
    """The compiled kernels against the NumPy reference, written separately from the spec:
    the same steps, end and fall-back counts, every history column within
    HISTORY_AGREEMENT of its largest value and every summary number within
    SUMMARY_AGREEMENT (relative)."""
    from rockimpact.macro.bimpam import COLUMNS

    launch = Launch(height=4.9, theta0=math.radians(theta), spin=spin)
    fast = BIMPAM().solve(launch)
    plain = BIMPAM(backend="numpy").solve(launch)
    assert plain.summary.ended == fast.summary.ended == "separation"
    assert len(plain.table["t"]) == len(fast.table["t"])
    for col in COLUMNS:
        scale = np.abs(fast.table[col]).max()
        np.testing.assert_allclose(plain.table[col], fast.table[col], rtol=0,
                                   atol=HISTORY_AGREEMENT * scale, err_msg=col)
    a, b = fast.summary.as_dict(), plain.summary.as_dict()
    assert a.keys() == b.keys()
    for key, value in a.items():
        if isinstance(value, float):
            assert b[key] == pytest.approx(value, rel=SUMMARY_AGREEMENT, abs=1e-300), key
        else:
            assert b[key] == value, key
    for key, value in fast.ledger.items():
        assert plain.ledger[key] == pytest.approx(value, rel=SUMMARY_AGREEMENT), key


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_vertical_impact_is_well_conditioned_to_its_separation(backend):
    """A change of 2e-12 in H moves the restitution by rounding only, and the run ends at the
    same step: p' comes from the springs' V_s (spec §4 step 2). Taken from the total V, the
    dashpot's lag near separation grew perturbations 3-5 times a step; this change moved e_z
    by 3e-4 and the end by a step."""
    model = BIMPAM(backend=backend)
    a, b = (model.solve(Launch(height=4.9 * (1 + d))) for d in (0.0, 2e-12))
    assert len(a.table["t"]) == len(b.table["t"])
    assert abs(b.summary.e_z - a.summary.e_z) < 1e-9 * a.summary.e_z


def test_the_reference_is_not_the_kernels_with_their_decorators_off():
    """The numpy backend is the package macro.reference, whose functions are its own code:
    from the kernel modules it takes only the layout of the vectors (upper-case names),
    loads no file a second time, and the kernels keep no switch for it."""
    import ast
    import inspect
    from pathlib import Path

    from rockimpact.macro import bimpam, constitutive, kernels, reference

    assert bimpam._backend("numpy") is reference.kernels
    home = Path(reference.__file__).parent
    for module in (reference.constitutive, reference.kernels):
        assert Path(module.__file__).parent == home
        for name, obj in vars(module).items():
            if inspect.isfunction(obj) and obj.__module__.startswith("rockimpact"):
                assert Path(obj.__code__.co_filename).parent == home, name
        tree = ast.parse(Path(module.__file__).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 2:
                assert all(a.name.isupper() for a in node.names), ast.dump(node)
            if isinstance(node, ast.Name):
                assert node.id not in ("exec", "eval", "importlib", "_REFERENCE"), node.id
    for compiled in (constitutive, kernels):
        assert "_REFERENCE" not in Path(compiled.__file__).read_text()
    assert reference.kernels.integrate is not kernels.integrate


@pytest.mark.parametrize("height", [4.9, 38.6])
def test_energy_ledger_closes(model, height):
    for theta in THETAS:
        r = model.solve(Launch(height=height, theta0=math.radians(theta)))
        assert r.summary.energy_error < 1e-3, (height, theta, r.summary.energy_error)
        led = r.ledger
        balance = (led["e_kin_in"] + led["gravity_work"] - led["kinetic"] - led["rotational"]
                   - led["viscoplastic"] - led["radiation"] - led["slip"] - led["elastic"])
        assert abs(balance) < 1e-3 * led["e_kin_in"]
        assert led["viscoplastic"] > 0.0 and led["radiation"] > 0.0
        if theta == 0.0:  # a vertical impact: the slider takes most of the energy
            assert led["viscoplastic"] > 0.8 * led["e_kin_in"]


def test_halving_the_step_changes_peaks_below_half_a_percent():
    for theta in (0.0, 40.0):
        launch = Launch(height=4.9, theta0=math.radians(theta))
        coarse = BIMPAM().solve(launch).summary.as_dict()
        fine = BIMPAM(dt=BIMPAM().dt / 2).solve(launch).summary.as_dict()
        for key in ("a_z_peak_g", "a_x_peak_g", "u_z_max"):
            if coarse[key] > 0:
                assert abs(coarse[key] / fine[key] - 1) < 5e-3, (theta, key)


def test_separation_and_rest(model):
    fast = model.solve(Launch(height=4.9)).summary
    assert fast.ended == "separation" and 0 < fast.e_z < 0.3
    slow = model.solve(Launch(speed=0.2)).summary
    assert slow.ended == "rest" and slow.e_z == 0.0
    table = model.solve(Launch(speed=0.2)).table
    # at rest the soil carries the weight
    assert table["V"][-1] == pytest.approx(model.block.mass * 9.81, rel=0.05)  # slow creep


def test_vertical_impact_stays_vertical(model):
    r = model.solve(Launch(height=4.9))
    assert np.all(r.table["H"] == 0) and np.all(r.table["x"] == 0)
    assert r.summary.e_x is None and r.summary.rot_energy_ratio == 0.0


def test_the_papers_statements_over_inclination(inclined):
    az = [s.a_z_peak_g for s in inclined]
    assert all(b < a for a, b in zip(az, az[1:])), az       # a_z,peak falls with theta0
    assert all(s.rot_energy_ratio < 0.05 for s in inclined[1:])  # sphere: little spin
    ex = [s.e_x for s in inclined[1:]]
    assert max(ex) - min(ex) < 0.15, ex                      # e_x nearly independent of theta0
    assert all(s.e_z < 0.5 * s.e_x for s in inclined[1:])  # v_z cut far more than v_x
    tax = [s.t_ax_peak for s in inclined[1:]]
    assert all(b > a for a, b in zip(tax, tax[1:]))           # a_x peaks later with theta0


def test_peaks_grow_with_fall_height(model):
    heights = [4.9, 10.0, 20.0, 38.6]
    out = model.solve_many(np.sqrt(2 * 9.81 * np.array(heights)))
    assert np.all(np.diff(out["a_z_peak_g"]) > 0) and np.all(np.diff(out["u_z_max"]) > 0)
    # Hertz-family scaling (validation.md V11): a ~ H^0.6, u ~ H^0.4 within about 15 %
    slope_a = np.polyfit(np.log(heights), np.log(out["a_z_peak_g"]), 1)[0]
    slope_u = np.polyfit(np.log(heights), np.log(out["u_z_max"]), 1)[0]
    assert 0.5 < slope_a < 0.7 and 0.3 < slope_u < 0.5


def test_batch_matches_single(model):
    thetas = np.radians([0.0, 25.0, 50.0])
    out = model.solve_many(9.8, thetas)
    for k, th in enumerate(thetas):
        s = model.solve(Launch(speed=9.8, theta0=th)).summary
        assert out["a_z_peak_g"][k] == pytest.approx(s.a_z_peak_g, rel=1e-12)
        assert out["u_z_max"][k] == pytest.approx(s.u_z_max, rel=1e-12)


def test_impact_law_is_mirror_symmetric_and_checks_direction(model):
    v = np.array([[3.0, -9.0], [-3.0, -9.0]])
    res = impact_law(v, model=model)
    np.testing.assert_allclose(res.velocity_out[0], res.velocity_out[1] * [-1, 1])
    assert res.spin_out[0] == pytest.approx(-res.spin_out[1])
    single = impact_law((0.0, -9.8), model=model)
    direct = model.solve(Launch(speed=9.8)).summary
    assert single.velocity_out[1] == pytest.approx(direct.v_z_final)
    assert single.peak_force == pytest.approx(direct.V_peak)
    with pytest.raises(ParameterError, match="into the stratum"):
        impact_law((1.0, 2.0), model=model)


def test_the_impact_law_table_is_the_solver_seen_in_the_stratums_frame(model, tmp_path,
                                                                         capsys):
    """``bimpam law``: each row's restitution is the direct solve's (r_n = e_z, r_t = e_x on
    a level stratum), r_t is undefined for a normal impact, the CSV header names units,
    and on a slope the frame turns with the stratum (a launch along its normal keeps
    |v_out| = the solve's speed)."""
    import csv

    from rockimpact.cli import main
    from rockimpact.macro.impact_law import LAW_COLUMNS, impact_law_table

    rows = impact_law_table([9.8], [0.0, 30.0], model=model)
    for row, theta in zip(rows, (0.0, 30.0)):
        s = model.solve(Launch(speed=9.8, theta0=math.radians(theta))).summary
        assert row["r_n"] == pytest.approx(s.e_z, rel=1e-9)
        assert math.isnan(row["r_t"]) if theta == 0 else row["r_t"] == pytest.approx(s.e_x, rel=1e-9)
        assert row["duration"] == pytest.approx(s.contact_duration, rel=1e-9)
    slope = math.radians(20.0)
    (row,) = impact_law_table([9.8], [0.0], slope=slope, model=model)
    s = model.solve(Launch(speed=9.8, slope=slope)).summary
    assert row["r_speed"] * 9.8 == pytest.approx(math.hypot(s.v_x_final, s.v_z_final), rel=1e-9)
    out = tmp_path / "law.csv"
    assert main(["bimpam", "law", "--speeds", "5", "10", "--thetas", "0", "45", "--out",
                 str(out)]) == 0
    with out.open() as f:
        table = list(csv.reader(f))
    assert table[0][:3] == ["speed_in [m/s]", "theta_in [deg]", "v_n_in [m/s]"]
    assert len(table) == 5 and len(table[0]) == len(LAW_COLUMNS)
    assert main(["bimpam", "law", "--speeds", "-5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--speeds must be positive and finite, got -5 [m/s] (entry 0)" in err


def test_calibration_recovers_a_known_history():
    launch = Launch(height=4.9)
    truth = BIMPAM(parameters=BIMPAMParameters(gamma_v=12.0, c_v=3.0))
    table = truth.solve(launch).table
    t = np.linspace(0, table["t"][-1], 120)
    az = np.interp(t, table["t"], table["az"])
    start = BIMPAM()
    before = np.sqrt(np.mean((np.interp(t, *[start.solve(launch).table[c] for c in ("t", "az")])
                              - az) ** 2))
    fit = calibrate(t, az, launch, model=start, fit=("gamma_v", "c_v"))
    assert fit.relative_error < 0.01 and fit.rms_az < 0.2 * before
    assert fit.parameters.gamma_v == pytest.approx(12.0, rel=0.1)


@pytest.mark.parametrize("bad, match", [
    (lambda: Launch(height=4.9, theta0=math.radians(90)), "theta0"),
    (lambda: Launch(height=-1.0), "fall height"),
    (lambda: Launch(), "exactly one"),
    (lambda: MacroBlock(mass=0.0), "mass"),
    (lambda: MacroBlock(radius=-0.45), "radius"),
    (lambda: BIMPAMParameters(nu=0.6), "nu"),
    (lambda: BIMPAMParameters(gamma_v=0.0), "gamma_v"),
    (lambda: BIMPAMOptions(nucleus="G3"), "nucleus"),
    (lambda: BIMPAM(dt=-1.0), "dt"),
])
def test_bad_input_names_the_parameter(bad, match):
    with pytest.raises(ParameterError, match=match):
        bad()


def test_newton_failure_is_reported_not_returned():
    hopeless = BIMPAM(options=BIMPAMOptions(newton_tolerance=1e-300))
    with pytest.raises(ConvergenceError, match=r"step \d+ \(t = "):
        hopeless.solve(Launch(height=4.9, theta0=math.radians(30)))


@pytest.mark.parametrize("option, value", [
    ("nucleus", "G2"), ("length", "footprint"), ("confinement", "geostatic"),
    ("capacity_angle", "critical"), ("hardening", "ploughing"), ("potential", "no_dilatancy"),
    ("sliding", "strict"), ("slide_test", "trial"), ("dashpot", "parallel"),
    ("footprint", "hertz"), ("lever", "cap_centroid"), ("direction", "explicit")])
def test_every_open_choice_runs_and_closes_its_ledger(option, value):
    m = BIMPAM(options=BIMPAMOptions(**{option: value}))
    s = m.solve(Launch(height=4.9, theta0=math.radians(30))).summary
    assert s.a_z_peak_g > 1 and s.energy_error < 5e-3, (option, s.energy_error)


def test_elliptical_block_rotates_more_than_a_sphere():
    launch = Launch(height=4.9, theta0=math.radians(30))
    sphere = BIMPAM().solve(launch).summary
    flat = BIMPAM(MacroBlock(aspect_ratio=1.5, orientation=0.3)).solve(launch).summary
    assert flat.rot_energy_ratio > sphere.rot_energy_ratio
    assert flat.energy_error < 1e-3


def test_cli_prints_the_summary(capsys):
    from rockimpact.cli import main

    assert main(["bimpam", "--height", "4.9", "--theta", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("a_z_peak_g", "a_x_peak_g", "t_az_peak", "t_ax_peak", "u_z_max", "u_x_final",
                "e_z", "e_x", "rot_energy_ratio", "contact_duration", "energy_error"):
        assert key in out
    assert main(["bimpam", "--theta", "90"]) == 2


def test_cli_sweep_writes_csv_and_figures(tmp_path, capsys):
    from rockimpact.cli import main

    assert main(["bimpam", "sweep", "--heights", "4.9", "20", "--thetas", "0", "30",
                 "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["figures"]) == 5 and all((tmp_path / p.split("/")[-1]).exists()
                                             for p in out["figures"])
    lines = (tmp_path / "bimpam_sweep.csv").read_text().splitlines()
    assert len(lines) == 5


def test_a_run_whose_ledger_does_not_close_is_flagged():
    from rockimpact.macro.bimpam import LedgerWarning

    unstable = BIMPAM(options=BIMPAMOptions(nucleus="G2", confinement="geostatic",
                                            hardening="ploughing"))
    with pytest.warns(LedgerWarning, match="reduce dt"):
        unstable.solve_many(9.805, math.radians(60))


def test_impact_on_a_slope(model):
    slope = math.radians(20)
    r = model.solve(Launch(height=4.9, slope=slope))     # velocity along the normal
    s = r.summary
    assert s.energy_error < 1e-3 and s.ended == "separation"
    x, z = r.table["x"][-1], r.table["z"][-1]
    assert x * math.cos(slope) - z * math.sin(slope) > 0.0   # gravity pulls it down-slope
    assert s.e_n is not None and s.e_t is None     # no tangential speed at launch
    # the same impact through the impact law: arriving along -n
    v = -Launch(height=4.9).v0 * np.array([math.sin(slope), math.cos(slope)])
    law = impact_law(v, slope=slope, model=model)
    assert law.velocity_out == pytest.approx([s.v_x_final, s.v_z_final], rel=1e-9)
    with pytest.raises(ParameterError, match="down-slope"):
        impact_law((-6.0, -9.0), slope=slope, model=model)
    with pytest.raises(ParameterError, match="up-slope"):
        model.solve_many(9.8, -0.3, slope=slope)


def test_unloading_stiffness_leaves_the_loading_branch_alone():
    launch = Launch(height=4.9)
    base = BIMPAM().solve(launch)
    stiff = BIMPAM(options=BIMPAMOptions(unloading_stiffness=3.0)).solve(launch)
    k = int(np.argmax(base.table["az"]))     # loading up to the peak is identical
    np.testing.assert_allclose(stiff.table["az"][:k], base.table["az"][:k], rtol=1e-12)
    assert stiff.summary.e_z < base.summary.e_z  # a stiffer unloading returns less


def test_labiouse_modulus_inverts_the_peak_force():
    from rockimpact.macro.sweep import labiouse_modulus, labiouse_peak_force

    f = labiouse_peak_force(4.9, 850.0, 0.45, 15e6)
    assert labiouse_modulus(float(f), 4.9, 850.0, 0.45) == pytest.approx(15e6, rel=1e-12)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_newton_jacobian_is_the_derivative_of_the_overstress_and_rate(backend):
    """overstress_slopes and plastic_speed_slope against central differences, over random
    loads inside the cone, with and without tip rounding and the no-heave potential."""
    from rockimpact.macro import constitutive
    from rockimpact.macro import reference

    C = constitutive if backend == "numba" else reference.constitutive
    rng = np.random.default_rng(3)
    p = BIMPAM()._p()
    vm, width, rho_c, checked = 3e5, 0.5, 0.8, 0
    for tip in (0.0, 0.05):
        for potential in (0.0, 1.0):
            p[C.P_TIP], p[C.P_POTENTIAL] = tip, potential
            for _ in range(40):
                V = rng.uniform(0.05, 1.0) * vm * rho_c
                q = np.array([V, rng.uniform(-0.5, 0.5) * V * p[C.P_MU],
                              rng.uniform(-0.5, 0.5) * V * p[C.P_PSI] * width])
                F, nv, ns, nr, dF, dn, exact = C.overstress_slopes(*q, vm, width, rho_c, p)
                assert exact
                for j in range(3):
                    step = np.zeros(3)
                    step[j] = 1e-6 * (abs(q[j]) + 1e-3 * V)
                    up = np.array(C.overstress(*(q + step), vm, width, rho_c, False, p))
                    down = np.array(C.overstress(*(q - step), vm, width, rho_c, False, p))
                    numeric = (up - down) / (2 * step[j])
                    analytic = np.array([dF[j], *np.reshape(dn, (3, 3))[:, j]])
                    assert np.allclose(analytic, numeric, rtol=1e-5,
                                       atol=1e-5 * np.abs(numeric).max()), (tip, potential, j)
                    checked += 1
    assert checked == 480
    for F in (0.1, 0.79, 0.81, 2.0, 5.0):  # both branches of the exponential nucleus
        numeric = (C.plastic_speed(F * (1 + 1e-7), width, 0.45, p)
                   - C.plastic_speed(F * (1 - 1e-7), width, 0.45, p)) / (2e-7 * F)
        assert C.plastic_speed_slope(F, width, 0.45, p) == pytest.approx(numeric, rel=1e-5)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_load_next_to_the_penetration_axis_has_the_axis_direction(backend):
    """|(h, m)|/xi from 1e-13 to 1e-6 (a near-vertical launch): the tip-rounded family is
    evaluated without cancellation, so F tends to its axis value xi/rho_c - 1 and n to
    (1, 0, 0) continuously, with slopes, instead of dividing 0 by 0."""
    from rockimpact.macro import constitutive
    from rockimpact.macro import reference

    C = constitutive if backend == "numba" else reference.constitutive
    p = BIMPAM()._p()
    vm, V, rho_c = 3e5, 1e5, 0.8
    axis = V / vm / rho_c - 1.0
    for r in (1e-13, 1e-10, 1.5e-10, 1e-6):
        F, nv, ns, nr = C.overstress(V, r * V * p[C.P_MU], 0.0, vm, 0.5, rho_c, False, p)
        assert F == pytest.approx(axis, abs=1e-9) and nv == pytest.approx(1.0, abs=1e-9)
        assert 0.0 < ns < 1e-4 and nr == 0.0
        assert C.overstress_slopes(V, r * V * p[C.P_MU], 0.0, vm, 0.5, rho_c, p)[-1]
