"""The impact summary: the block's response to one impact, as both models report it.

A DEM-FE run (:mod:`rockimpact.scenes.impact`), the DEM drop and BIMPAM
(:mod:`rockimpact.macro`) each give an :class:`ImpactSummary`; the command line, the JSON
and HDF5 outputs and the tests read its fields. Times count from the first contact;
accelerations are the soil's action over the mass (gravity excluded), in g.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import constants


@dataclass(frozen=True)
class ImpactSummary:
    """The block's response to one impact.

    Attributes
    ----------
    a_z_peak_g, a_x_peak_g : float
        Peak vertical deceleration and peak horizontal acceleration [g].
    t_az_peak, t_ax_peak : float
        Their times [s].
    u_z_max : float
        Largest penetration [m].
    u_x_final : float
        Horizontal displacement since the launch, at the end [m].
    v_x_final, v_z_final : float
        Velocity at the end [m/s].
    e_z, e_x : float or None
        Restitution, the final over the launch velocity component in z and x, in absolute
        value (None where the launch has no such component) [-].
    rot_energy_ratio : float
        Largest rotational energy over the energy at launch, E_rot,max / (m V0^2 / 2) [-].
    contact_duration : float
        [s].
    e_kin_in : float
        Kinetic energy at launch [J] (BIMPAM counts an initial spin in it too).
    energy_error : float
        The energy ledger's residual over ``e_kin_in`` [-]: a DEM run's at the end of the
        impact, BIMPAM's largest along it.
    """

    a_z_peak_g: float
    t_az_peak: float
    a_x_peak_g: float
    t_ax_peak: float
    u_z_max: float
    u_x_final: float
    v_x_final: float
    v_z_final: float
    e_z: float | None
    e_x: float | None
    rot_energy_ratio: float
    contact_duration: float
    e_kin_in: float
    energy_error: float

    #: The unit of each field.
    UNITS = {"a_z_peak_g": "g", "t_az_peak": "s", "a_x_peak_g": "g", "t_ax_peak": "s",
             "u_z_max": "m", "u_x_final": "m", "v_x_final": "m/s", "v_z_final": "m/s",
             "e_z": "-", "e_x": "-", "rot_energy_ratio": "-", "contact_duration": "s",
             "e_kin_in": "J", "energy_error": "-"}

    #: What the command line's table shows, in order.
    SHOWN = ("a_z_peak_g", "t_az_peak", "a_x_peak_g", "t_ax_peak", "u_z_max", "u_x_final",
             "e_z", "e_x", "rot_energy_ratio", "contact_duration", "energy_error")

    def as_dict(self) -> dict:
        """Every field (None where undefined), JSON-ready."""
        return {k: _plain(v) for k, v in asdict(self).items()}

    @classmethod
    def from_block_table(cls, table, position0, v0, velocity, energy_error: float,
                         dt: float, mass: float, radius: float) -> "ImpactSummary":
        """The summary of a DEM run from its block table (one row a step from the launch):
        the block's centre ``position0`` (3,) [m] and velocity ``v0`` (3,) [m/s] at launch,
        its ``velocity`` (3,) at the end [m/s], the ledger's ``energy_error`` [-], the step
        ``dt`` [s], the block's ``mass`` [kg] and ``radius`` [m] (a solid sphere: I = 2/5 m
        R^2)."""
        rows = len(table)
        t = table["t"] - table["t"][0] + dt if rows else np.zeros(1)
        az, ax = (table["az"], table["ax"]) if rows else (np.zeros(1), np.zeros(1))
        kz, kx = int(np.argmax(az)), int(np.argmax(np.abs(ax)))
        touching = np.flatnonzero(np.abs(table["V"]) > 0) if rows else np.zeros(0, int)
        e_in = 0.5 * mass * float(v0 @ v0)
        spin = table["spin"] if rows else np.zeros(1)
        rot = 0.4 * mass * radius**2 * 0.5 * spin**2
        g = constants.GRAVITY
        return cls(
            a_z_peak_g=float(az[kz] / g), t_az_peak=float(t[kz]),
            a_x_peak_g=float(abs(ax[kx]) / g), t_ax_peak=float(t[kx]),
            u_z_max=float(position0[2] - table["z"].min()) if rows else 0.0,
            u_x_final=float(table["x"][-1] - position0[0]) if rows else 0.0,
            v_x_final=float(velocity[0]), v_z_final=float(velocity[2]),
            e_z=(abs(float(velocity[2]) / v0[2])
                 if abs(v0[2]) > 1e-12 * np.linalg.norm(v0) else None),
            e_x=abs(float(velocity[0]) / v0[0]) if abs(v0[0]) > 1e-12 else None,
            rot_energy_ratio=float(rot.max() / e_in),
            contact_duration=float(t[touching[-1]]) if touching.size else 0.0,
            e_kin_in=e_in, energy_error=float(energy_error))


def _plain(value):
    """A JSON-ready number (numpy scalars as Python's)."""
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    return value
