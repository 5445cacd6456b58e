"""Design sweeps of BIMPAM over fall heights and inclinations, their CSV, and the figures
that mirror the seed paper's Figs. 6 and 10-13."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .bimpam import BIMPAM
from .parameters import G, Launch

#: Summary fields written per impact.
FIELDS = ("height", "theta0_deg", "v0", "a_z_peak_g", "t_az_peak", "a_x_peak_g", "t_ax_peak",
          "u_z_max", "u_x_final", "e_z", "e_x", "rot_energy_ratio", "contact_duration",
          "energy_error", "V_peak", "ended")


def labiouse_peak_force(height, mass: float, radius: float, plate_modulus: float):
    """Labiouse et al. (1994): F_max = 1.765 M_E^0.4 R^0.2 (m g H)^0.6 [kN] with M_E in
    kN/m2, R in m, m g in kN and H in m; returns newtons for ``plate_modulus`` [Pa]."""
    h = np.asarray(height, float)
    weight_kn = mass * G / 1e3
    return 1e3 * 1.765 * (plate_modulus / 1e3) ** 0.4 * radius ** 0.2 * (weight_kn * h) ** 0.6


def labiouse_modulus(peak_force: float, height: float, mass: float, radius: float) -> float:
    """The plate-load modulus M_E [Pa] for which :func:`labiouse_peak_force` gives
    ``peak_force`` [N] (the inverse of F = 1.765 M_E^0.4 R^0.2 (m g H)^0.6)."""
    weight_kn = mass * G / 1e3
    ratio = (peak_force / 1e3) / (1.765 * radius ** 0.2 * (weight_kn * height) ** 0.6)
    return 1e3 * ratio ** (1.0 / 0.4)


def run(model: BIMPAM, heights, thetas) -> list[dict]:
    """One summary row per (height [m], theta0 [rad]) pair (batch solve). theta0 = 0 is
    always included: the vertical impact normalises Fig. 12 and makes Fig. 6."""
    thetas = np.union1d(np.asarray(thetas, float), [0.0])
    H, T = np.meshgrid(np.asarray(heights, float), thetas, indexing="ij")
    v0 = np.sqrt(2 * G * H)
    out = model.solve_many(v0.ravel(), T.ravel())
    rows = []
    for i, (h, th) in enumerate(zip(H.ravel(), T.ravel())):
        row = {"height": float(h), "theta0_deg": math.degrees(th), "v0": float(v0.ravel()[i])}
        for k in FIELDS[3:]:
            value = out[k][i]
            row[k] = str(value) if k == "ended" else float(value)
        rows.append(row)
    return rows


def write_csv(rows: list[dict], path) -> Path:
    """Write the sweep's rows (:data:`FIELDS`, SI units, theta0 in degrees) as CSV."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in FIELDS})
    return path


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figures(model: BIMPAM, rows: list[dict], out, plate_modulus: float = 15e6,
            reference_height: float = 4.9) -> list[Path]:
    """Write fig06 ... fig13 PNGs into ``out``; returns their paths."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    heights = sorted({r["height"] for r in rows})
    thetas = sorted({r["theta0_deg"] for r in rows})
    if thetas[0] != 0.0:
        raise ParameterError("the sweep's rows must hold theta0 = 0 (sweep.run adds it)")
    vertical = [r for r in rows if r["theta0_deg"] == 0.0]

    # Fig. 6: peak deceleration and penetration against the fall height
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    h = np.array([r["height"] for r in vertical])
    ax[0].plot(h, [r["a_z_peak_g"] for r in vertical], "o", label="BIMPAM")
    hh = np.linspace(min(heights), max(heights), 100)
    lab = labiouse_peak_force(hh, model.block.mass, model.block.radius, plate_modulus)
    a_lab = lab / (model.block.mass * G)
    ax[0].plot(hh, a_lab, "k-", label=f"Labiouse et al. 1994, M_E = {plate_modulus / 1e6:g} MPa")
    ax[0].fill_between(hh, 0.9 * a_lab, 1.1 * a_lab, color="0.85")
    ax[0].set(xlabel="fall height H [m]", ylabel="a_z,peak [g]")
    ax[0].legend(fontsize=7)
    ax[1].plot(h, [r["u_z_max"] * 1e3 for r in vertical], "o")
    ax[1].set(xlabel="fall height H [m]", ylabel="u_z,max [mm]")
    fig.suptitle("BIMPAM, vertical impacts (theta0 = 0)")
    paths.append(_save(fig, out / "fig06_peaks_vs_height.png", plt))

    # Figs. 10 and 11: histories, trajectory and load path at the reference height
    h_ref = min(heights, key=lambda x: abs(x - reference_height))
    at = f"BIMPAM, H = {h_ref:g} m (V0 = {math.sqrt(2 * G * h_ref):.2f} m/s)"
    fig10, ax10 = plt.subplots(3, 2, figsize=(9, 8), sharex=True)
    fig11, ax11 = plt.subplots(1, 2, figsize=(9, 3.6))
    for th in thetas:
        table = model.solve(Launch(theta0=math.radians(th), height=h_ref)).table
        t = table["t"] * 1e3
        for k, (col, label, scale) in enumerate((("az", "a_z [g]", 1 / G), ("ax", "a_x [g]", 1 / G),
                                                 ("vz", "v_z [m/s]", 1), ("vx", "v_x [m/s]", 1),
                                                 ("z", "u_z [mm]", -1e3), ("x", "u_x [mm]", 1e3))):
            a = ax10[k // 2, k % 2]
            a.plot(t, scale * table[col], label=f"theta0 = {th:g} deg")
            a.set_ylabel(label)
        ax11[0].plot(table["x"] * 1e3, table["z"] * 1e3, label=f"{th:g} deg")
        ax11[1].plot(table["H_t"] / 1e3, table["V_n"] / 1e3, label=f"{th:g} deg")
    ax10[2, 0].set_xlabel("t [ms]")
    ax10[2, 1].set_xlabel("t [ms]")
    ax10[0, 0].legend(fontsize=7)
    fig10.suptitle(at)
    paths.append(_save(fig10, out / "fig10_histories.png", plt))
    ax11[0].set(xlabel="x [mm]", ylabel="z [mm]", title="trajectory of the centre")
    ax11[1].set(xlabel="H [kN]", ylabel="V [kN]", title="load path (V against H)")
    ax11[0].legend(fontsize=7)
    fig11.suptitle(at)
    paths.append(_save(fig11, out / "fig11_trajectory_load_path.png", plt))

    # Figs. 12 and 13: against the inclination at the reference height
    at_ref = sorted((r for r in rows if r["height"] == h_ref), key=lambda r: r["theta0_deg"])
    th = np.array([r["theta0_deg"] for r in at_ref])
    a0 = at_ref[0]["a_z_peak_g"]
    fig, ax = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
    for a, key, label in ((ax[0, 0], "a_z_peak_g", "a_z,peak / a_z,0"),
                          (ax[0, 1], "a_x_peak_g", "a_x,peak / a_z,0"),
                          (ax[1, 0], "e_z", "e_z"), (ax[1, 1], "e_x", "e_x")):
        values = np.array([r[key] for r in at_ref], float)
        a.plot(th, values / a0 if key.startswith("a_") else values, "o-")
        a.set_ylabel(label)
    ax[1, 0].set_xlabel("theta0 [deg]")
    ax[1, 1].set_xlabel("theta0 [deg]")
    fig.suptitle(at)
    paths.append(_save(fig, out / "fig12_vs_inclination.png", plt))
    fig, ax = plt.subplots(figsize=(4.5, 3.6))
    ax.plot(th, [r["rot_energy_ratio"] for r in at_ref], "o-")
    ax.set(xlabel="theta0 [deg]", ylabel="E_rot,max / E_kin,in [-]", title=at)
    paths.append(_save(fig, out / "fig13_rotational_energy.png", plt))
    return paths


def _save(fig, path: Path, plt) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
