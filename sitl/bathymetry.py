"""The seabed: its depth under every point of the local NED frame.

Two shapes of relief about the mean depth (``Environment.seafloor_depth_m``: SIM_FLOOR_M,
``--seafloor``), which can change at run time, so SIM_FLOOR_M moves the whole bottom up or down
(``Environment.bottom_depth_m`` adds the two):

- ``SlopedBottom`` (the default): a plane sloping down at ``slope`` (m per m) toward the
  direction ``slope_dir_deg`` (from north, clockwise), plus sand-wave ripples: a sinusoid of
  amplitude ``ripple_m`` and wavelength ``wavelength_m`` along ``ripple_dir_deg``:

      z(n, e) = mean + slope (n cos a + e sin a) + ripple sin(2 pi (n cos b + e sin b) / L)

  The default (1 % toward north-east, 0.5 m ripples of 40 m) keeps a 60 m mean under the
  origin, so a vehicle near the origin sees today's depths to within a metre or two.
- ``GridBottom`` (``--bathymetry FILE``): a depth at every node of a regular grid, bilinear
  between nodes and held at the edge value outside the grid. File format, one statement a line
  (``#`` starts a comment)::

      cell_m 10                 # node spacing, metres
      origin_ne_m -100 -50      # where the first node of the first row is (north, east)
      60.0 60.5 61.0 ...        # one row of depths (m, > 0) per line: east along a row,
      60.2 60.6 61.3 ...        # each row one cell further north than the one before

  Every row has the same number of depths (at least two rows of two). A line that is not
  one of these is refused naming its line. Loaded, the grid's own mean becomes SIM_FLOOR_M
  (its relief is the grid minus that mean); setting SIM_FLOOR_M then shifts the grid, and the
  sloped bottom's SIM_FLOOR_* shape parameters are not offered (sitl.params.param_defs).

``relief_m(n, e)`` and ``gradient(n, e)`` (dz/dn, dz/de) are what the DVL beams and the
ground-truth height need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from .linefile import numbers, statements


class BathymetryError(ValueError):
    """A bathymetry file that cannot be used; the message names the file and line."""


@dataclass
class SlopedBottom:
    slope: float = 0.01                  # m per m, down toward slope_dir_deg
    slope_dir_deg: float = 45.0
    ripple_m: float = 0.5                # amplitude (half the crest-to-trough height)
    wavelength_m: float = 40.0
    ripple_dir_deg: float = 0.0          # the ripples vary along this direction (crests across it)

    def _terms(self, n: float, e: float):
        a, b = math.radians(self.slope_dir_deg), math.radians(self.ripple_dir_deg)
        k = 2.0 * math.pi / self.wavelength_m
        phase = k * (n * math.cos(b) + e * math.sin(b))
        return a, b, k, phase

    def relief_m(self, n: float, e: float) -> float:
        a, _, _, phase = self._terms(n, e)
        return self.slope * (n * math.cos(a) + e * math.sin(a)) + self.ripple_m * math.sin(phase)

    def gradient(self, n: float, e: float) -> tuple[float, float]:
        a, b, k, phase = self._terms(n, e)
        r = self.ripple_m * k * math.cos(phase)
        return self.slope * math.cos(a) + r * math.cos(b), self.slope * math.sin(a) + r * math.sin(b)


class GridBottom:
    """Depths at grid nodes, bilinear between them, the edge value outside."""

    def __init__(self, depths: list[list[float]], cell_m: float, origin_ne_m: tuple[float, float]):
        self.rows = [list(r) for r in depths]
        self.cell_m = float(cell_m)
        self.origin_ne_m = (float(origin_ne_m[0]), float(origin_ne_m[1]))
        self.mean_m = sum(map(sum, self.rows)) / (len(self.rows) * len(self.rows[0]))

    def _cell(self, n: float, e: float):
        ni, nj = len(self.rows), len(self.rows[0])
        fi = min(max((n - self.origin_ne_m[0]) / self.cell_m, 0.0), ni - 1.0)
        fj = min(max((e - self.origin_ne_m[1]) / self.cell_m, 0.0), nj - 1.0)
        i, j = min(int(fi), ni - 2), min(int(fj), nj - 2)
        return i, j, fi - i, fj - j

    def relief_m(self, n: float, e: float) -> float:
        """The bilinear depth minus the grid's mean."""
        i, j, s, t = self._cell(n, e)
        r0, r1 = self.rows[i], self.rows[i + 1]
        z = (r0[j] * (1 - s) * (1 - t) + r0[j + 1] * (1 - s) * t + r1[j] * s * (1 - t) + r1[j + 1] * s * t)
        return z - self.mean_m

    def gradient(self, n: float, e: float) -> tuple[float, float]:
        # Central differences over a tenth of a cell: the bilinear surface's slope (0 outside the grid).
        h = 0.05 * self.cell_m
        return ((self.relief_m(n + h, e) - self.relief_m(n - h, e)) / (2 * h),
                (self.relief_m(n, e + h) - self.relief_m(n, e - h)) / (2 * h))


def load_grid(path: str | Path) -> GridBottom:
    """Read a bathymetry grid file (format in the module docstring); a bad line is named."""
    cell = origin = None
    rows: list[list[float]] = []
    for where, words in statements(path, BathymetryError, "bathymetry"):
        if words[0] == "cell_m":
            if rows or len(words) != 2:
                raise BathymetryError(f"{where}: cell_m takes one number and comes before the depths")
            cell = numbers(words[1:], where, BathymetryError)[0]
            if not cell > 0:
                raise BathymetryError(f"{where}: cell_m must be > 0")
        elif words[0] == "origin_ne_m":
            if rows or len(words) != 3:
                raise BathymetryError(f"{where}: origin_ne_m takes two numbers (north east), before the depths")
            origin = tuple(numbers(words[1:], where, BathymetryError))
        else:
            row = numbers(words, where, BathymetryError)
            if any(z <= 0 for z in row):
                raise BathymetryError(f"{where}: depths must be > 0 (metres below the surface)")
            if rows and len(row) != len(rows[0]):
                raise BathymetryError(f"{where}: {len(row)} depths, but the first row has {len(rows[0])}")
            rows.append(row)
    if cell is None or origin is None:
        raise BathymetryError(f"{path}: needs a cell_m line and an origin_ne_m line")
    if len(rows) < 2 or len(rows[0]) < 2:
        raise BathymetryError(f"{path}: needs at least two rows of two depths")
    return GridBottom(rows, cell, origin)
