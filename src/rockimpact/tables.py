"""Tidy tables (one column per quantity, SI units), and the block table both models write.

The block table has the same columns for a DEM-FE run and for BIMPAM, so the two models
compare by joining tables. The impact plane is x-z (z up, x the horizontal direction of the
launch); rotations and moments are about +y.
"""

from __future__ import annotations

import numpy as np

#: Block table: time [s], position [m], velocity [m/s], acceleration from the soil's
#: action F/m [m/s2] (what an embedded accelerometer reads: gravity excluded), rotation
#: about y [rad], spin about y [rad/s], vertical and horizontal force of the soil on the
#: block V, H [N], moment about the centre M [N m].
BLOCK_COLUMNS = ("t", "x", "z", "vx", "vz", "ax", "az", "rotation", "spin", "V", "H", "M")

#: Units of the block table's columns.
BLOCK_UNITS = {"t": "s", "x": "m", "z": "m", "vx": "m/s", "vz": "m/s", "ax": "m/s2",
               "az": "m/s2", "rotation": "rad", "spin": "rad/s", "V": "N", "H": "N",
               "M": "N m"}


class Table:
    """Rows appended one at a time (or given as one array), read as columns."""

    def __init__(self, columns, units=None):
        self.columns = tuple(columns)
        self.units = dict(units or {})
        self._data = np.zeros((0, len(self.columns)))  # rows gathered so far
        self._rows: list[tuple] = []                    # rows appended since

    @classmethod
    def from_array(cls, columns, data: np.ndarray, units=None) -> "Table":
        """A table holding (a copy of) the rows of the 2-D array ``data``, one column per
        name."""
        table = cls(columns, units)
        if data.ndim != 2 or data.shape[1] != len(table.columns):
            raise ValueError(f"data of shape {data.shape} does not fit {len(table.columns)} columns")
        table._data = np.array(data, dtype=float)
        return table

    def append(self, *row) -> None:
        if len(row) != len(self.columns):
            raise ValueError(f"a row of {len(row)} values for {len(self.columns)} columns")
        self._rows.append(tuple(float(v) for v in row))

    def _gathered(self) -> np.ndarray:
        """All rows as one (n, columns) array (appended rows joined once)."""
        if self._rows:
            self._data = np.vstack([self._data, np.array(self._rows, dtype=float)])
            self._rows = []
        return self._data

    def __len__(self) -> int:
        return self._data.shape[0] + len(self._rows)

    def __getitem__(self, name: str) -> np.ndarray:
        return self._gathered()[:, self.columns.index(name)].copy()

    def as_dict(self) -> dict[str, np.ndarray]:
        data = self._gathered()
        return {c: data[:, k].copy() for k, c in enumerate(self.columns)}
