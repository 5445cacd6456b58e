"""
The paper's DEM-FE campaigns, with packing bands
================================================

The source paper's figures of its coupled campaign, redrawn from the tables that
``make paper`` stores in ``examples/paper/results/`` (it runs the campaign files of
``examples/paper/`` and copies their ``ensemble.csv`` and ``histories.csv``): every DEM-FE
curve or point is the mean over the packings with its 95 % band, BIMPAM dashed beside it.
Nothing is computed here. The campaigns run at demo scale (a 2 m x 2 m x 1.5 m stratum in a
1 m far field, about 12,750 grains; the paper's 4 m cube needs 26 min a packing here), so
the numbers are the demo's, not the paper's (docs page *paper*).
"""

import csv
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from rockimpact import constants
from rockimpact.macro.sweep import labiouse_modulus, labiouse_peak_force

try:
    HERE = Path(__file__).resolve().parent
except NameError:  # sphinx-gallery runs the file's code without __file__
    HERE = Path.cwd()
RESULTS = HERE / "paper" / "results"
MASS, RADIUS = constants.BLOCK_MASS, constants.BLOCK_RADIUS


def table(name: str, kind: str) -> list[dict]:
    """The stored table ``kind`` ("ensemble" or "histories") of campaign ``name``, numbers as
    floats."""
    with open(RESULTS / name / f"{kind}.csv") as f:
        return [{k: _number(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _number(text):
    try:
        return float(text)
    except ValueError:
        return text


def column(rows, name):
    return np.array([r[name] for r in rows], dtype=float)


def band(ax, rows, name, scale, colour, label):
    """A history's mean with its 95 % band while every packing's impact lasts (a mean of
    fewer would jump where one ends), and BIMPAM's dashed."""
    t = column(rows, "t") * 1e3
    n = column(rows, f"{name}_n")
    every = n == n.max()
    mean, half = column(rows, f"{name}_mean") * scale, column(rows, f"{name}_ci95") * scale
    ax.plot(t[every], mean[every], color=colour, label=label)
    ax.fill_between(t[every], (mean - half)[every], (mean + half)[every], color=colour,
                    alpha=0.2, linewidth=0)
    ax.plot(t, column(rows, f"bimpam_{name}") * scale, color=colour, ls="--", lw=1)


def by(rows, key):
    """The rows of each value of ``key``, in order."""
    values = sorted({r[key] for r in rows})
    return [(v, [r for r in rows if r[key] == v]) for v in values]


HISTORIES = (("a_z_g", 1.0, "$a_z$ [g]"), ("v_z", 1.0, "$v_z$ [m/s]"), ("u_z", 1e3, "$u_z$ [mm]"))
COLOURS = ("k", "C0", "C3", "C2", "C1", "C4")


def history_figure(groups, title, histories=HISTORIES):
    """One panel per history (rows of three), a band per (label, rows) of ``groups``."""
    rows_of_panels = -(-len(histories) // 3)
    fig, axes = plt.subplots(rows_of_panels, 3, figsize=(12, 3.6 * rows_of_panels),
                             constrained_layout=True, squeeze=False)
    axes = axes.ravel()
    for (label, rows), colour in zip(groups, COLOURS):
        for ax, (name, scale, axis_label) in zip(axes, histories):
            band(ax, rows, name, scale, colour, label)
            ax.set_xlabel("t [ms]")
            ax.set_ylabel(axis_label)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig

# %%
# Fig. 3: the reference test
# --------------------------
# H = 4.9 m, theta0 = 0, five packings, at the paper's K_n/D50 = 90 MPa and at 190 MPa,
# the stiffness that carries its measured wave speed (the second reading, docs page
# *paper*; the ``_stiff`` campaigns).
READINGS = (("", "90 MPa"), ("_stiff", "190 MPa"))
# The paper's own scale (the 4 m cube of 141k grains in L = 6 m) over five packings, from
# the stored tables of the reference points of ``benchmarks/accuracy_paper_reference.toml``
# (docs page *accuracy*), at H = 4.9 and 20 m.


def paper_scale(kind):
    """The rows of the paper-scale reference's table ``kind``."""
    return [r for r in table("accuracy_paper", kind) if r.get("scale", "paper") == "paper"]


references = [(f"demo, {label}", table(f"fig03_reference{suffix}", "histories"))
              for suffix, label in READINGS]
references.append(("paper scale, 90 MPa", [r for r in paper_scale("histories")
                                           if r["height"] == 4.9]))
n_reference = int(max(column(references[0][1], "u_z_n")))
history_figure([(f"DEM-FE {label}, {int(max(column(rows, 'u_z_n')))} packings", rows)
                for label, rows in references],
               "Fig. 3: the reference test (BIMPAM dashed)")

# %%
# Fig. 5: the interparticle friction
# ----------------------------------
# Both readings of the stiffness, a figure each.


def figure_per_reading(campaign, key, symbol, title):
    """One history figure per reading of the stiffness, a band per value of ``key`` of the
    campaign's stored histories (BIMPAM, which has no such key, is the same in each)."""
    for suffix, label in READINGS:
        groups = by(table(f"{campaign}{suffix}", "histories"), key)
        history_figure([(f"{symbol} = {value:g}", rows) for value, rows in groups],
                       f"{title}, K_n/D50 = {label}, demo scale (BIMPAM dashed, the same for "
                       f"every {symbol})")


figure_per_reading("fig05_friction", "friction", "mu", "Fig. 5: friction mu")

# %%
# Fig. 6: the fall height
# -----------------------
# The Labiouse et al. (1994) correlation, itself a (m g H)^0.6 law, takes the plate-load
# modulus that fits the reference test (Fig. 3's five packings); the Hertz-family ratios
# a(H)/a(4.9) = (H/4.9)^0.6 and u ~ H^0.4 start from this campaign's own 4.9 m means. Both
# readings of the paper's stiffness: its K_n/D50 = 90 MPa, and 190 MPa, which carries its
# measured wave speed (250-300 m/s).
heights = table("fig06_heights", "ensemble")
H = column(heights, "height")
a, u = column(heights, "a_z_peak_g_mean"), column(heights, "u_z_max_mean") * 1e3
G = constants.GRAVITY
reference_peak = table("fig03_reference", "ensemble")[0]["a_z_peak_g_mean"]
plate_modulus = labiouse_modulus(MASS * G * reference_peak, 4.9, MASS, RADIUS)
smooth = np.linspace(H.min(), H.max(), 100)
stiff = table("fig06_heights_stiff", "ensemble")  # K_n/D50 = 190 MPa: about 275 m/s
a_stiff, u_stiff = column(stiff, "a_z_peak_g_mean"), column(stiff, "u_z_max_mean") * 1e3
ENSEMBLES = ((heights, dict(fmt="o-", color="C3", label="DEM-FE, 90 MPa (95 %)")),
             (stiff, dict(fmt="^-", color="C1", label="DEM-FE, $K_n/D_{50}$ = 190 MPa")),
             (paper_scale("ensemble"), dict(fmt="*", ms=10, color="C4",
                                            label="DEM-FE, paper scale, 90 MPa")))
fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
for ax, name, scale, power, axis_label in (
        (axes[0], "a_z_peak_g", 1.0, 0.6, "$a_{z,peak}$ [g]"),
        (axes[1], "u_z_max", 1e3, 0.4, "$u_{z,max}$ [mm]")):
    for rows, style in ENSEMBLES:
        ax.errorbar(column(rows, "height"), column(rows, f"{name}_mean") * scale,
                    yerr=column(rows, f"{name}_ci95") * scale, capsize=3, **style)
    ax.plot(H, column(heights, f"bimpam_{name}") * scale, "s--", color="C0", label="BIMPAM")
    first = column(heights, f"{name}_mean")[0] * scale
    ax.plot(smooth, first * (smooth / H[0]) ** power, "k:", lw=1,
            label=f"$(H/4.9)^{{{power:g}}}$")
    ax.set_ylabel(axis_label)
axes[0].plot(smooth, labiouse_peak_force(smooth, MASS, RADIUS, plate_modulus) / (MASS * G),
             "k-", lw=1, label=f"Labiouse, $M_E$ = {plate_modulus / 1e6:.1f} MPa")
for ax in axes:
    ax.set_xlabel("H [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle(f"Fig. 6: the fall height, demo scale ({int(heights[0]['n'])} packings a "
             "height; the paper's scale at 4.9 and 20 m, five)")
height_ratio = a / a[0], (H / H[0]) ** 0.6  # printed in the docs' table
penetration_ratio = u / u[0], (H / H[0]) ** 0.4

# %%
# Fig. 7: the velocity field under the impact point
# -------------------------------------------------
# The grains' velocity in the x-z section (the slab ``|y| < 1.5 D50`` binned in cells of
# 1.5 D50, each cell's momentum over its mass), the mean over the packings of
# ``fig07_velocity_field`` (the reference test; below it ``fig03_reference_stiff``, the
# second reading of the stiffness), at 5 ms (the paper's instant A) and three
# later instants, the block where it stands then: each arrow gives the direction, its colour
# the speed (a logarithmic scale: the speeds span four decades, those below 1 cm/s drawn in
# its lowest colour).
FIELDS = (("90 MPa", table("fig07_velocity_field", "field")),
          ("190 MPa", table("fig03_reference_stiff", "field")))
FIELD_INSTANTS = (0.005, 0.010, 0.020, 0.030)
SPEEDS = matplotlib.colors.LogNorm(0.01, 10.0)  # [m/s]
fig, axes = plt.subplots(len(FIELDS), len(FIELD_INSTANTS), figsize=(14, 6.6),
                         constrained_layout=True, sharex=True, sharey=True)


def field_at(field, instant):
    """The cells of ``field`` that hold grains at ``instant`` [s]."""
    return [r for r in field if abs(r["t"] - instant) < 1e-9 and r["vz_n"] > 0]


for row, (label, field) in zip(axes, FIELDS):
    for ax, instant in zip(row, FIELD_INSTANTS):
        cells = field_at(field, instant)
        ax.set_title(f"t = {instant * 1e3:g} ms, K_n/D50 = {label}", fontsize=9)
        if not cells:  # every packing's impact had ended
            continue
        x, z = column(cells, "x"), column(cells, "z")
        vx, vz = column(cells, "vx_mean"), column(cells, "vz_mean")
        speed = np.hypot(vx, vz)  # arrows of one length (the direction), coloured by speed
        arrows = ax.quiver(x, z, vx / speed, vz / speed, speed, cmap="viridis", norm=SPEEDS,
                           scale=15.0, scale_units="width", width=0.008, pivot="middle")
        ax.add_patch(plt.Circle((cells[0]["block_x"], cells[0]["block_z"]), RADIUS,
                                fill=False, color="C3", lw=1.5))
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_aspect("equal")
    row[0].set_ylabel("z [m]")
for ax in axes[-1]:
    ax.set_xlabel("x [m]")
fig.colorbar(arrows, ax=axes, label="|v| [m/s]", shrink=0.6, extend="both")
fig.suptitle("Fig. 7: the grains' velocity field, reference test, demo scale")


def mean_vz(field, instant, x_range, z_range):
    """The mean vz [m/s] of the cells of ``field`` with ``|x|`` and z in the ranges [m] at
    ``instant``."""
    return float(np.mean([r["vz_mean"] for r in field_at(field, instant)
                          if x_range[0] <= abs(r["x"]) < x_range[1]
                          and z_range[0] < r["z"] < z_range[1]]))


# under the block at 5 ms, beside it near the surface at 10 ms (printed in the docs)
under_vz_5ms = [mean_vz(field, 0.005, (0.0, 0.1), (-0.4, 0.0)) for _, field in FIELDS]
beside_vz_10ms = [mean_vz(field, 0.010, (0.3, 0.8), (-0.3, 0.0)) for _, field in FIELDS]

# %%
# Fig. 8: stresses under and beside the block
# --------------------------------------------
# The reference test's measurement spheres at z/R = -1.33 that fit in the demo box
# (x/R = 0 and 1.11; the paper's also 2.22 and 3.33): sigma_z (compression positive here)
# and k = sigma_x/sigma_z against Rankine's active and passive coefficients at
# phi' = 35 deg, which the paper draws beside them; both readings of the stiffness at demo
# scale, and the paper's scale, whose box holds the sphere at x/R = 2.22 too.
K_ACTIVE = (1 - np.sin(np.radians(35))) / (1 + np.sin(np.radians(35)))
K_PASSIVE = 1.0 / K_ACTIVE
fig, grid = plt.subplots(2, 2, figsize=(10, 7.2), constrained_layout=True)
SPHERES = ((0.0, "C3"), (1.11, "C0"), (2.22, "C2"))
under_k_min, beside_k_start, beside_k_max = {}, {}, {}
panels = [(grid[0], f"fig03_reference{suffix}", label, style)
          for (suffix, label), style in zip(READINGS, ("o-", "^--"))]
panels.append((grid[1], None, "paper scale", "o-"))
for axes, name, label, style in panels:
    spheres = (table(name, "probes") if name else
               [r for r in paper_scale("probes") if r["height"] == 4.9])
    for k, (x_over_r, colour) in enumerate(SPHERES):
        if f"k_{k}_n" not in spheres[0] or (name and x_over_r > 2):  # not in the demo box
            continue
        every = column(spheres, f"sigma_z_{k}_n") == max(column(spheres, f"sigma_z_{k}_n"))
        t = column(spheres, "t")[every] * 1e3
        for ax, quantity, scale in ((axes[0], f"sigma_z_{k}", -1e-3), (axes[1], f"k_{k}", 1.0)):
            mean = column(spheres, f"{quantity}_mean")[every] * scale
            half = np.abs(column(spheres, f"{quantity}_ci95")[every] * scale)
            ax.plot(t, mean, style, ms=3, color=colour, label=f"x/R = {x_over_r:g}, {label}")
            ax.fill_between(t, mean - half, mean + half, color=colour, alpha=0.15,
                            linewidth=0)
            if quantity == "k_0":  # as drawn: while every packing's impact lasts
                under_k_min[label] = float(np.nanmin(mean))
            elif quantity == "k_1":
                beside_k_start[label] = float(mean[0])  # the first sample every packing has
                beside_k_max[label] = float(np.nanmax(mean))
for axes in grid:
    axes[1].axhline(K_ACTIVE, color="k", ls=":", lw=1, label="$k_a$ (35 deg)")
    axes[1].axhline(K_PASSIVE, color="k", ls="-.", lw=1, label="$k_p$ (35 deg)")
    axes[1].set_yscale("log")
    axes[0].set_ylabel(r"$\sigma_z$ [kPa]")
    axes[1].set_ylabel(r"$k = \sigma_x/\sigma_z$")
    for ax in axes:
        ax.set_xlabel("t [ms]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
fig.suptitle("Fig. 8: the spheres at z/R = -1.33, reference test\n(top: demo scale, 90 MPa "
             "solid, 190 MPa dashed; below: the paper's scale)")

# %%
# Fig. 9: penetration and coordination for the heights
# -----------------------------------------------------
# u_z(t) for each fall height, and the coordination number in the sphere at z/R = -1.78
# under the impact point (the last sphere).
coordination_min = {}
for suffix, label in READINGS:
    heights_h = table(f"fig06_heights{suffix}", "histories")
    heights_p = table(f"fig06_heights{suffix}", "probes")
    last = max(int(c.split("_")[1]) for c in heights_p[0] if c.startswith("coordination_")
               and c.endswith("_mean"))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    coordination_min[label] = {}
    for (height, rows), (_, probes), colour in zip(by(heights_h, "height"),
                                                    by(heights_p, "height"), COLOURS):
        band(axes[0], rows, "u_z", 1e3, colour, f"H = {height:g} m")
        n = column(probes, f"coordination_{last}_n")
        every = n == n.max()
        t = column(probes, "t")[every] * 1e3
        z = column(probes, f"coordination_{last}_mean")[every]
        half = column(probes, f"coordination_{last}_ci95")[every]
        axes[1].plot(t, z, "o-", ms=3, color=colour, label=f"H = {height:g} m")
        axes[1].fill_between(t, z - half, z + half, color=colour, alpha=0.2, linewidth=0)
        coordination_min[label][height] = float(np.nanmin(z))
    axes[0].set_ylabel("$u_z$ [mm]")
    axes[1].set_ylabel("coordination Z at z/R = -1.78")
    for ax in axes:
        ax.set_xlabel("t [ms]")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Fig. 9: u_z(t) and the coordination under the block, K_n/D50 = {label}, "
                 "demo scale (BIMPAM dashed)")

# %%
# Fig. 10: the inclined campaign
# ------------------------------
# V0 = 9.8 m/s at theta0 = 0, 20, 40 and 60 deg: the histories of a_z, v_z, u_z, a_x, v_x
# and u_x.
inclined_h = table("fig10_inclined", "histories")
history_figure([(f"theta0 = {theta:g} deg", rows) for theta, rows in by(inclined_h, "theta0")],
               "Fig. 10: histories of the inclined impacts, demo scale (BIMPAM dashed)",
               (("a_z_g", 1.0, "$a_z$ [g]"), ("v_z", 1.0, "$v_z$ [m/s]"),
                ("u_z", 1e3, "$u_z$ [mm]"), ("a_x_g", 1.0, "$a_x$ [g]"),
                ("v_x", 1.0, "$v_x$ [m/s]"), ("u_x", 1e3, "$u_x$ [mm]")))

# %%
# Fig. 11: trajectory and load path
# ---------------------------------
# The block's path, u_z against u_x (the packings' mean displacements at each instant), and
# its generalised load path, the soil's force on the block F_z = m a_z against F_x = m a_x,
# while every packing's impact lasts, under both readings of the stiffness; BIMPAM dashed.
fig, grid = plt.subplots(2, 2, figsize=(11, 8.0), constrained_layout=True)
deflection = {}
for axes, (suffix, reading) in zip(grid, READINGS):
    histories_of = by(table(f"fig10_inclined{suffix}", "histories"), "theta0")
    for (theta0, rows), colour in zip(histories_of, COLOURS):
        every = column(rows, "u_z_n") == column(rows, "u_z_n").max()
        for prefix, style, label in (("", "-", f"theta0 = {theta0:g} deg"),
                                     ("bimpam_", "--", None)):
            mean = "" if prefix else "_mean"
            ux, uz = (column(rows, f"{prefix}u_{c}{mean}") * 1e3 for c in "xz")
            fx, fz = (column(rows, f"{prefix}a_{c}_g{mean}") * MASS * G * 1e-3 for c in "xz")
            keep = every if not prefix else np.isfinite(ux)
            axes[0].plot(ux[keep], uz[keep], style, color=colour, label=label)
            axes[1].plot(fx[keep], fz[keep], style, color=colour, lw=1 if prefix else 1.5,
                         label=label)
    deflection[reading] = [float(np.nanmax(column(rows, "u_x_mean")))
                           for _, rows in histories_of]
    axes[0].set_ylabel(f"$u_z$ [mm] (down), K_n/D50 = {reading}")
    axes[0].invert_yaxis()
    axes[1].set_ylabel(f"$F_z = m a_z$ [kN], K_n/D50 = {reading}")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
grid[1][0].set_xlabel("$u_x$ [mm]")
grid[1][1].set_xlabel("$F_x = m a_x$ [kN]")
fig.suptitle("Fig. 11: trajectory and load path, demo scale (BIMPAM dashed)")

# %%
# Figs. 12-13: peaks, restitution and rotation
# --------------------------------------------
# The peaks over the vertical impact's a_z,peak (as the paper's Fig. 12), the restitution
# coefficients and the rotational energy against theta0.
inclined = table("fig10_inclined", "ensemble")
theta = column(inclined, "theta0")
upright = next(r for r in inclined if r["theta0"] == 0)
vertical = {"dem": upright["a_z_peak_g_mean"], "bimpam": upright["bimpam_a_z_peak_g"]}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), constrained_layout=True)
panels = ((axes[0], (("a_z_peak_g", "C3", "$a_{z,peak}/a_{z,0}$"),
                     ("a_x_peak_g", "C0", "$a_{x,peak}/a_{z,0}$")), True),
          (axes[1], (("e_z", "C3", "$e_z$"), ("e_x", "C0", "$e_x$")), False),
          (axes[2], (("rot_energy_ratio", "C2", "$E_{rot,max}/E_{in}$"),), False))
for ax, series, normalised in panels:
    for name, colour, label in series:
        dem = 1.0 / vertical["dem"] if normalised else 1.0  # each model over its own a_z,0
        mac = 1.0 / vertical["bimpam"] if normalised else 1.0
        ax.errorbar(theta, column(inclined, f"{name}_mean") * dem,
                    yerr=column(inclined, f"{name}_ci95") * dem, fmt="o-", color=colour,
                    capsize=3, label=f"{label} DEM-FE")
        ax.plot(theta, column(inclined, f"bimpam_{name}") * mac, "s--", color=colour,
                label=f"{label} BIMPAM")
    ax.set_xlabel("theta0 [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle("Figs. 12-13: peaks, restitution and rotation against theta0, demo scale")

# %%
# Fig. 14: the uniformity coefficient
# -----------------------------------
figure_per_reading("fig14_cu", "cu", "Cu", "Fig. 14: the uniformity coefficient Cu")

# %%
# Fig. 15: crushable grains
# -------------------------
# a_z,peak against H for Hertz-Mindlin grains that do not break and the same grains
# crushable, on the same three strata (``fig15_crushing``, crushing.md's placeholder
# strengths), with Fig. 6's linear grains, BIMPAM and the Labiouse correlation of the
# reference test beside; and the penetration at the highest H, rigid against crushable.
crushing = table("fig15_crushing", "ensemble")
fig, axes = plt.subplots(1, 2, figsize=(11, 3.9), constrained_layout=True)
ax = axes[0]
for crushable, marker, colour, label in ((0, "o-", "C3", "Hertz, unbreakable"),
                                         (1, "s-", "C2", "Hertz, crushable")):
    rows = [r for r in crushing if r["crushable"] == crushable]
    ax.errorbar(column(rows, "height"), column(rows, "a_z_peak_g_mean"),
                yerr=column(rows, "a_z_peak_g_ci95"), fmt=marker, color=colour, capsize=3,
                label=f"DEM-FE, {label}")
ax.plot(H, a, "o:", color="0.5", label="DEM-FE, linear (Fig. 6)")
ax.plot(H, column(heights, "bimpam_a_z_peak_g"), "s--", color="C0", label="BIMPAM")
ax.plot(smooth, labiouse_peak_force(smooth, MASS, RADIUS, plate_modulus) / (MASS * G), "k-",
        lw=1, label=f"Labiouse, $M_E$ = {plate_modulus / 1e6:.1f} MPa")
ax.set_xlabel("H [m]")
ax.set_ylabel("$a_{z,peak}$ [g]")
crushing_h = table("fig15_crushing", "histories")
highest = max(r["height"] for r in crushing_h)
for crushable, colour, label in ((0, "C3", "unbreakable"), (1, "C2", "crushable")):
    rows = [r for r in crushing_h if r["height"] == highest and r["crushable"] == crushable]
    band(axes[1], rows, "u_z", 1e3, colour, label)
axes[1].set_xlabel("t [ms]")
axes[1].set_ylabel(f"$u_z$ at H = {highest:g} m [mm]")
for ax in axes:
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle("Fig. 15: rigid and crushable grains, demo scale (BIMPAM dashed)")
crushing_heights = column([r for r in crushing if r["crushable"] == 0], "height")
crushing_peaks = {c: column([r for r in crushing if r["crushable"] == c], "a_z_peak_g_mean")
                  for c in (0, 1)}  # unbreakable, crushable [g], by height
labiouse_g = labiouse_peak_force(crushing_heights, MASS, RADIUS, plate_modulus) / (MASS * G)
crushed = [r for r in table("fig15_crushing", "campaign") if r["model"] == "dem-fe"
           and r["crushable"] == 1]
breaks = {h: float(np.mean([r["breakage.breaks"] for r in crushed if r["height"] == h]))
          for h in sorted({r["height"] for r in crushed})}  # printed in the docs
