"""Contact contour and beam grid of the beam-spring networks (seed ch. 2.3, Fig. 2.3-2.5, 3.2).

The contour C is a closed polygon in the shoe frame (x forward from the rear tip C_1, y left).
For any x it is cut by the line x = const between y_-(x) and y_+(x) (the right and left
portions of C in the seed's notation). The patch is partitioned into square beams of side c
on a regular grid; neighbouring beams (4-neighbours and diagonals, (3.6)) are joined by
linear springs k_e = E h (2.7)/(3.4). The spring network is returned as a sparse stiffness
operator K acting on the stacked tip displacements [d_x0, d_y0, d_x1, ...], f_e = -K d, the
small-deformation linearisation of (2.7)/(3.5) about the rest configuration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from shoe_contact.core.errors import GeometryError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: grid offsets of the springs of one beam counted once: +x, +y, +x+y, +x-y (3.6)
_NEIGHBOUR_OFFSETS = ((1, 0), (0, 1), (1, 1), (1, -1))


def polygon_area(x: FloatArray, y: FloatArray) -> float:
    """Signed area of a polygon (shoelace formula), positive when counter-clockwise."""
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@dataclass(frozen=True)
class Contour:
    """Closed contact contour polygon C in the shoe frame.

    Attributes:
        x: [m] vertex x coordinates, counter-clockwise.
        y: [m] vertex y coordinates.
    """

    x: FloatArray
    y: FloatArray

    @classmethod
    def from_lists(cls, xs: list[float], ys: list[float], mirror_y: bool = False) -> Contour:
        """Build a contour from config lists; ``mirror_y`` turns a left shoe into a right one.

        Raises:
            GeometryError: lengths differ, fewer than 3 vertices, non-finite values or no area.
        """
        x = np.asarray(xs, dtype=float)
        y = np.asarray(ys, dtype=float)
        if x.shape != y.shape or x.ndim != 1:
            raise GeometryError(
                f"contour_x and contour_y must be equal-length lists, got {x.shape} and {y.shape}"
            )
        if x.size < 3:
            raise GeometryError(f"a contour needs at least 3 vertices, got {x.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise GeometryError("contour vertices must be finite numbers")
        if mirror_y:
            x, y = x[::-1].copy(), -y[::-1]
        area = polygon_area(x, y)
        if area < 0.0:
            x, y = x[::-1].copy(), y[::-1].copy()
            area = -area
        if area < 1e-8:
            raise GeometryError(
                f"contour has no area ({area:.3g} m^2): check shoe.contour_x / contour_y"
            )
        return cls(x, y)

    @property
    def area(self) -> float:
        """[m^2] enclosed area."""
        return abs(polygon_area(self.x, self.y))

    @property
    def length(self) -> float:
        """[m] l_s, the largest x of the contour (front tip C_2)."""
        return float(np.max(self.x))

    def y_bounds(self, xq: FloatArray) -> tuple[FloatArray, FloatArray]:
        """y_-(x) and y_+(x): where the line x = const cuts the contour (NaN outside it)."""
        xq = np.asarray(xq, dtype=float)
        x1, y1 = self.x, self.y
        x2, y2 = np.roll(self.x, -1), np.roll(self.y, -1)
        lo, hi = np.minimum(x1, x2), np.maximum(x1, x2)
        q = xq[:, None]
        hit = (q >= lo[None, :]) & (q <= hi[None, :])
        dx = x2 - x1
        slope = np.divide(y2 - y1, dx, out=np.zeros_like(dx), where=np.abs(dx) > 1e-12)
        yc = y1[None, :] + (q - x1[None, :]) * slope[None, :]
        vertical = np.abs(dx) <= 1e-12
        y_lo = np.where(vertical, np.minimum(y1, y2), np.nan)[None, :] * np.ones_like(q)
        y_hi = np.where(vertical, np.maximum(y1, y2), np.nan)[None, :] * np.ones_like(q)
        y_lo = np.where(vertical[None, :], y_lo, yc)
        y_hi = np.where(vertical[None, :], y_hi, yc)
        y_minus = np.where(hit, y_lo, np.inf).min(axis=1)
        y_plus = np.where(hit, y_hi, -np.inf).max(axis=1)
        inside = np.isfinite(y_minus) & np.isfinite(y_plus)
        return np.where(inside, y_minus, np.nan), np.where(inside, y_plus, np.nan)

    def contains(self, px: FloatArray, py: FloatArray) -> BoolArray:
        """Point-in-polygon test (even-odd ray casting), vectorised over points and edges."""
        px = np.asarray(px, dtype=float)[:, None]
        py = np.asarray(py, dtype=float)[:, None]
        x1, y1 = self.x[None, :], self.y[None, :]
        x2, y2 = np.roll(self.x, -1)[None, :], np.roll(self.y, -1)[None, :]
        straddle = (y1 > py) != (y2 > py)
        dy = np.where(straddle, y2 - y1, 1.0)
        x_cross = x1 + (py - y1) * (x2 - x1) / dy
        crossings = straddle & (px < x_cross)
        result: BoolArray = (np.count_nonzero(crossings, axis=1) % 2) == 1
        return result


@dataclass(frozen=True)
class BeamGrid:
    """Square beams of side c on a row-major grid (rows along x, cols along y).

    Attributes:
        cell_size: [m] beam side c (a in ch. 3).
        origin_x: [m] x of the centre of cell (0, 0).
        origin_y: [m] y of the centre of cell (0, 0).
        rows: number of cells along x.
        cols: number of cells along y.
        inside: (rows*cols,) cells whose centre lies inside the contour.
    """

    cell_size: float
    origin_x: float
    origin_y: float
    rows: int
    cols: int
    inside: BoolArray

    @classmethod
    def over_contour(cls, contour: Contour, cell_size: float) -> BeamGrid:
        """Cover the contour's bounding box with cells of side ``cell_size``.

        Raises:
            GeometryError: non-positive cell size or no cell centre inside the contour.
        """
        if not cell_size > 0.0:
            raise GeometryError(f"beam side c must be > 0, got {cell_size}")
        x0, x1 = float(contour.x.min()), float(contour.x.max())
        y0, y1 = float(contour.y.min()), float(contour.y.max())
        rows = max(1, int(np.ceil((x1 - x0) / cell_size)))
        cols = max(1, int(np.ceil((y1 - y0) / cell_size)))
        ox = x0 + 0.5 * ((x1 - x0) - (rows - 1) * cell_size)
        oy = y0 + 0.5 * ((y1 - y0) - (cols - 1) * cell_size)
        gx, gy = cls._centres(ox, oy, rows, cols, cell_size)
        inside = contour.contains(gx, gy)
        if not inside.any():
            raise GeometryError(
                f"no beam of side {cell_size} m fits inside the contour: use a smaller cell_size"
            )
        return cls(cell_size, ox, oy, rows, cols, inside)

    @classmethod
    def over_disc(cls, radius: float, cell_size: float) -> BeamGrid:
        """Beams whose centres lie in a disc of ``radius`` centred on the origin (ch. 3.4)."""
        if not (radius > 0.0 and cell_size > 0.0):
            raise GeometryError("disc radius and cell size must be > 0")
        n = max(1, int(np.ceil(2.0 * radius / cell_size)))
        o = -0.5 * (n - 1) * cell_size
        gx, gy = cls._centres(o, o, n, n, cell_size)
        inside = gx**2 + gy**2 <= radius**2 + 1e-15
        return cls(cell_size, o, o, n, n, inside)

    @staticmethod
    def _centres(
        ox: float, oy: float, rows: int, cols: int, c: float
    ) -> tuple[FloatArray, FloatArray]:
        ii, jj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
        return (ox + c * ii).ravel().astype(float), (oy + c * jj).ravel().astype(float)

    @property
    def centres(self) -> tuple[FloatArray, FloatArray]:
        """[m] x and y of every cell centre, row-major."""
        return self._centres(self.origin_x, self.origin_y, self.rows, self.cols, self.cell_size)

    def neighbour_edges(self, active: BoolArray) -> tuple[IntArray, IntArray, FloatArray]:
        """Springs between active cells: grid indices i, j and unit rest directions (E, 2)."""
        grid = active.reshape(self.rows, self.cols)
        idx = np.arange(self.rows * self.cols).reshape(self.rows, self.cols)
        ii: list[IntArray] = []
        jj: list[IntArray] = []
        dirs: list[FloatArray] = []
        for di, dj in _NEIGHBOUR_OFFSETS:
            r0, r1 = 0, self.rows - di
            c0, c1 = max(0, -dj), self.cols - max(0, dj)
            a = grid[r0:r1, c0:c1] & grid[r0 + di:r1 + di, c0 + dj:c1 + dj]
            src = idx[r0:r1, c0:c1][a]
            dst = idx[r0 + di:r1 + di, c0 + dj:c1 + dj][a]
            e = np.array([di, dj], dtype=float) / np.hypot(di, dj)
            ii.append(src.astype(np.int64))
            jj.append(dst.astype(np.int64))
            dirs.append(np.broadcast_to(e, (src.size, 2)))
        return np.concatenate(ii), np.concatenate(jj), np.concatenate(dirs).reshape(-1, 2)


def spring_stiffness(
    n_beams: int, i: IntArray, j: IntArray, e: FloatArray, k_e: float
) -> sp.csr_matrix:
    """Sparse 2N x 2N stiffness K of axial neighbour springs, so that f_e = -K d (2.7)/(3.4).

    Each spring (i, j) of stiffness ``k_e`` along the unit rest direction e contributes
    k_e e e^T to blocks (i, i) and (j, j) and -k_e e e^T to (i, j) and (j, i): the
    linearisation of (3.5) for displacements small against the beam side.

    Args:
        n_beams: N, number of beams (indices in ``i``/``j`` are 0..N-1).
        i: first beam of every spring.
        j: second beam of every spring.
        e: (E, 2) unit rest directions from i to j.
        k_e: [N/m] spring stiffness E h.
    """
    blocks = k_e * e[:, :, None] * e[:, None, :]  # (E, 2, 2)
    a, b = np.meshgrid(np.arange(2), np.arange(2), indexing="ij")
    rows_list = []
    cols_list = []
    vals_list = []
    for p, q, sign in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
        rows_list.append((2 * p[:, None, None] + a[None]).ravel())
        cols_list.append((2 * q[:, None, None] + b[None]).ravel())
        vals_list.append((sign * blocks).ravel())
    k = sp.coo_matrix(
        (np.concatenate(vals_list), (np.concatenate(rows_list), np.concatenate(cols_list))),
        shape=(2 * n_beams, 2 * n_beams),
    )
    return k.tocsr()
