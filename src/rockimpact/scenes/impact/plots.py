"""The coupled impact's standard figures (PNG): the block's a_z, v_z, u_z against time with
BIMPAM beside them, its trajectory and load path, the probe stresses, the energy stack."""

from __future__ import annotations

from pathlib import Path


from ... import constants

G = constants.GRAVITY


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _times(table):
    return (table["t"] - table["t"][0]) * 1e3


def plot_block(block, bimpam, path, title: str) -> Path:
    """a_z [g], v_z [m/s], u_z [mm] against t [ms]; trajectory; load path V(H)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    t = _times(block)
    series = [("az", lambda tb: tb["az"] / G, "$a_z$ [g]"),
              ("vz", lambda tb: tb["vz"], "$v_z$ [m/s]"),
              ("uz", lambda tb: (tb["z"][0] - tb["z"]) * 1e3, "$u_z$ [mm]")]
    for ax, (_, f, label) in zip(axes[0], series):
        ax.plot(t, f(block), color="C3", label="DEM-FE")
        if bimpam is not None:
            ax.plot(_times(bimpam), f(bimpam), color="C0", ls="--", label="BIMPAM")
        ax.set_xlabel("t [ms]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    ax = axes[1, 0]
    ax.plot((block["x"] - block["x"][0]) * 1e3, (block["z"] - block["z"][0]) * 1e3, color="C3")
    if bimpam is not None:
        ax.plot((bimpam["x"] - bimpam["x"][0]) * 1e3, (bimpam["z"] - bimpam["z"][0]) * 1e3,
                color="C0", ls="--")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title("trajectory of the centre")
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    ax.plot(block["H"] / 1e3, block["V"] / 1e3, color="C3")
    if bimpam is not None:
        ax.plot(bimpam["H"] / 1e3, bimpam["V"] / 1e3, color="C0", ls="--")
    ax.set_xlabel("H [kN]")
    ax.set_ylabel("V [kN]")
    ax.set_title("load path (V against H, as in the sweeps)")
    ax.grid(alpha=0.3)
    ax = axes[1, 2]
    ax.plot(t, block["ax"] / G, color="C3")
    if bimpam is not None:
        ax.plot(_times(bimpam), bimpam["ax"] / G, color="C0", ls="--")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("$a_x$ [g]")
    ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_probes(probes, x_over_r, z_over_r: float, coordination_z_over_r: float,
                path) -> Path:
    """sigma_z [kPa] and k = sigma_x / sigma_z of the measurement spheres at depth
    ``z_over_r`` and offsets ``x_over_r`` (R the block's radius), and the coordination of the
    last sphere, on the axis at ``coordination_z_over_r``, against time."""
    n_probes = sum(c.startswith("sigma_z_") for c in probes.columns)
    plt = _plt()
    fig, (a1, a2, a3) = plt.subplots(3, 1, sharex=True, figsize=(7, 8))
    t = _times(probes)
    for k in range(n_probes - 1):
        label = f"x/R = {x_over_r[k]:.2f}"
        a1.plot(t, -probes[f"sigma_z_{k}"] / 1e3, label=label)
        a2.plot(t, probes[f"k_{k}"], label=label)
    a3.plot(t, probes[f"coordination_{n_probes - 1}"], color="k")
    a1.set_ylabel(r"$-\sigma_z$ [kPa]")
    a1.set_title(f"measurement spheres at z/R = {z_over_r:.2f} under the impact point")
    a2.set_ylabel(r"$k = \sigma_x/\sigma_z$ [-]")
    a3.set_ylabel("coordination [-]")
    a3.set_title(f"coordination in the sphere at z/R = {coordination_z_over_r:.2f}, x/R = 0",
                 fontsize=10)
    a3.set_xlabel("t [ms]")
    a1.legend(fontsize=8)
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


#: The ledger's sinks, drawn as stacked bands: (columns summed, the band's label).
ENERGY_SINKS = (
    (("friction",), "friction (dissipated)"),
    (("contact_damping",), "contact dashpots (dissipated)"),
    (("contact_elastic",), "contact strain (stored)"),
    (("rotational",), "rotation (block and grains)"),
    (("far_field_kinetic", "far_field_strain"), "far field (kinetic + strain)"),
    (("radiated",), "radiated through the dashpots"),
)


def plot_grading(grading, path) -> Path:
    """The crushable grains' size curves before and after the impact (mass passing against
    the diameter, the fines below the comminution limit included)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(grading["d"] * 1e3, 100 * grading["passing_before"], color="C0",
                label="before")
    ax.semilogx(grading["d"] * 1e3, 100 * grading["passing_after"], color="C3",
                label="after (fines included)")
    ax.set_xlabel("diameter [mm]")
    ax.set_ylabel("passing by mass [%]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_energy(energy, e_in: float, path) -> Path:
    """Where the block's energy went, over its kinetic energy at impact: the energy the
    grains and the block gave up (kinetic and potential, net of the far field's static
    loads' work) as a line, and what took it as stacked bands, each labelled by what it
    holds; their gap is the ledger's error (dashed)."""
    plt = _plt()
    t = _times(energy)

    def change(*columns):
        return sum(energy[c] - energy[c][0] for c in columns) / e_in

    potential = change("potential") - change("far_field_static_work")
    given = -(change("kinetic") + potential)
    bands = [change(*columns) for columns, _ in ENERGY_SINKS]
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.stackplot(t, *bands, labels=[label for _, label in ENERGY_SINKS], alpha=0.8)
    ax.plot(t, given, "k-", lw=1.2, label="given up: translational kinetic + potential")
    ax.plot(t, change("total"), "k--", lw=1, label="ledger error")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel(r"energy since impact / $E_{kin,0}$ [-]")
    ax.set_title("where the block's energy went")
    ax.legend(fontsize=7, loc="center right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
