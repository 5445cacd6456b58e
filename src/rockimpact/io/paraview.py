"""ParaView output: the far field as an XDMF time series (meshio), on a trigger.

meshio 5.3.5 writes the heavy-data ``.h5`` file into the *current* directory while the
``.xdmf`` refers to it relative to its own folder (meshio issues 1442, 1518), so we write
from inside the output folder. Its XML index is written only when a writer closes: a crash
would lose every frame, so frames go into files of ``frames_per_file`` frames each
(``name_0000.xdmf``, ``name_0001.xdmf``, ...), every one complete once closed.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import meshio
from skfem.io.meshio import to_meshio

from ..roles import Recorder
from ..triggers import Every, Trigger


class XdmfSeries:
    """Point fields of a far-field mesh over time.

    Parameters
    ----------
    path : path-like
        Output stem, e.g. ``results/farfield.xdmf`` (files ``farfield_0000.xdmf`` + ``.h5``).
    mesh : FarFieldMesh
    frames_per_file : int
        Frames per closed XDMF file.
    """

    def __init__(self, path, mesh, frames_per_file: int = 50):
        path = Path(path)
        self.folder, self.stem = path.parent.resolve(), path.stem
        self.folder.mkdir(parents=True, exist_ok=True)
        m = to_meshio(mesh.mesh)
        self.points, self.cells = m.points, m.cells
        self.frames_per_file = int(frames_per_file)
        self.files: list[Path] = []
        self._writer = None
        self._frames = 0

    def write(self, time: float, point_data: dict) -> None:
        """One frame at ``time`` [s] with every field (arrays of one row per node)."""
        with contextlib.chdir(self.folder):
            if self._writer is None:
                name = f"{self.stem}_{len(self.files):04d}.xdmf"
                self.files.append(self.folder / name)
                self._writer = meshio.xdmf.TimeSeriesWriter(name)
                self._writer.__enter__()
                self._writer.write_points_cells(self.points, self.cells)
            self._writer.write_data(float(time), point_data=point_data)
            self._frames += 1
            if self._frames == self.frames_per_file:
                self._close_file()

    def _close_file(self) -> None:
        if self._writer is not None:
            with contextlib.chdir(self.folder):
                self._writer.__exit__(None, None, None)
            self._writer, self._frames = None, 0

    def close(self) -> None:
        self._close_file()


class FarFieldWriter(Recorder):
    """Writes the far field's displacement [m] and velocity [m/s] on a trigger."""

    def __init__(self, path, mesh, trigger: Trigger | None = None, frames_per_file: int = 50):
        self.trigger = trigger or Every(steps=10)
        self.series = XdmfSeries(path, mesh, frames_per_file)

    def record(self, snapshot) -> None:
        ff = snapshot.farfield
        self.series.write(snapshot.time, {"displacement": ff.displacement,
                                          "velocity": ff.velocity})

    def finish(self, snapshot) -> None:
        self.series.close()


class GrainWriter(Recorder):
    """Grains as VTU frames with a PVD index (ParaView), on a trigger: each frame
    ``grains_NNNN.vtu`` holds the centres with radius [m], velocity [m/s] and speed [m/s]
    (the velocity field of the paper's Fig. 7); ``forces_NNNN.vtu`` holds the force network,
    one line per touching pair with its normal force [N]. The PVD index is rewritten after
    every frame, so an interrupted run leaves a readable series."""

    def __init__(self, folder, trigger: Trigger | None = None):
        self.trigger = trigger or Every(steps=50)
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.frames: list[tuple[float, str, str]] = []

    def record(self, snapshot) -> None:
        import numpy as np

        p, c = snapshot.particles, snapshot.contacts
        k = len(self.frames)
        grains, forces = f"grains_{k:04d}.vtu", f"forces_{k:04d}.vtu"
        cells = [("vertex", np.arange(len(p)).reshape(-1, 1))]
        speed = np.linalg.norm(p.velocity, axis=1)
        meshio.write(self.folder / grains, meshio.Mesh(
            p.position, cells, point_data={"radius": p.radius, "velocity": p.velocity,
                                           "speed": speed}))
        rows, cols = c.pair_rows(), c.partners
        normal = p.position[cols] - p.position[rows]
        length = np.linalg.norm(normal, axis=1)
        touching = length < p.radius[rows] + p.radius[cols]
        fn = np.abs(np.einsum("kd,kd->k", c.pair_force[touching, 0:3],
                              normal[touching] / length[touching, None]))
        lines = np.column_stack([rows[touching], cols[touching]])
        meshio.write(self.folder / forces, meshio.Mesh(
            p.position, [("line", lines)], cell_data={"normal_force": [fn]}))
        self.frames.append((snapshot.time, grains, forces))
        self._write_index()

    def _write_index(self) -> None:
        for part, name in ((1, "grains.pvd"), (2, "forces.pvd")):
            entries = "\n".join(f'    <DataSet timestep="{frame[0]:.9g}" file="{frame[part]}"/>'
                                for frame in self.frames)
            (self.folder / name).write_text(
                '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                f"  <Collection>\n{entries}\n  </Collection>\n</VTKFile>\n")
