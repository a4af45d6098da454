"""Synthetic smart-shoe frames from a known pressure field (tests, benches, demos).

The floor pushes on the sole with pressure p(x, y) (inside the contour) and a tangential
traction proportional to it. The hindfoot sensor carries the part of the sole behind
``split_x`` and the forefoot sensor the rest; their wrenches are the exact integrals about
the shoe origin (M = r x F with r on the sole plane z = 0), as shoe_ingest publishes them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shoe_contact.core.estimator import ShoeSample
from shoe_contact.core.geometry import BeamGrid, Contour, FloatArray

PressureField = Callable[[FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True)
class SyntheticShoe:
    """Contour, pressure-cell layout and a fine integration grid."""

    contour: Contour
    cell_x: FloatArray
    cell_y: FloatArray
    cell_area: FloatArray
    split_x: float = 0.12
    resolution: float = 0.001

    @classmethod
    def from_geometry(cls, contour_x: list[float], contour_y: list[float],
                      rows_x: list[float], cols_y: list[float], cell_area: float,
                      mirror_y: bool = False) -> SyntheticShoe:
        """Build from the shoe_geometry.yaml lists (8 x 4 cells clipped to the contour)."""
        contour = Contour.from_lists(contour_x, contour_y, mirror_y)
        cx, cy = np.meshgrid(np.asarray(rows_x, float), np.asarray(cols_y, float), indexing="ij")
        cx, cy = cx.ravel(), cy.ravel()
        if mirror_y:
            cy = -cy
        inside = contour.contains(cx, cy)
        return cls(contour, cx[inside], cy[inside], np.full(int(inside.sum()), cell_area))

    def frame(self, stamp: float, pressure: PressureField, shear: tuple[float, float] = (0, 0),
              normal_force: float | None = None) -> tuple[ShoeSample, dict[str, float]]:
        """One frame; ``shear`` is the tangential force [N] (floor on shoe) spread ∝ pressure.

        Returns the sample and the ground truth (F_n, COP x/y, F_x, F_y).
        """
        g = BeamGrid.over_contour(self.contour, self.resolution)
        gx, gy = g.centres
        gx, gy = gx[g.inside], gy[g.inside]
        p = np.clip(pressure(gx, gy), 0.0, None)
        da = self.resolution**2
        if normal_force is not None:
            p = p * (normal_force / max(float(p.sum()) * da, 1e-12))
        fz = p * da
        fn = float(fz.sum())
        share = fz / fn if fn > 0 else fz
        fx, fy = shear[0] * share, shear[1] * share

        def wrench(mask: FloatArray) -> tuple[float, ...]:
            fzm, fxm, fym = fz * mask, fx * mask, fy * mask
            # r = (x, y, 0): M = (y Fz, -x Fz, x Fy - y Fx)
            return (float(fxm.sum()), float(fym.sum()), float(fzm.sum()),
                    float((gy * fzm).sum()), float(-(gx * fzm).sum()),
                    float((gx * fym - gy * fxm).sum()))

        heel_mask = (gx < self.split_x).astype(float)
        cells = np.clip(pressure(self.cell_x, self.cell_y), 0.0, None)
        if normal_force is not None:
            total_raw = float(np.clip(pressure(gx, gy), 0.0, None).sum()) * da
            cells = cells * (normal_force / max(total_raw, 1e-12))
        sample = ShoeSample(stamp, wrench(heel_mask), wrench(1.0 - heel_mask), cells,
                            self.cell_x.copy(), self.cell_y.copy(), self.cell_area.copy())
        truth = {"normal_force": fn,
                 "cop_x": float((gx * fz).sum()) / fn if fn > 0 else float("nan"),
                 "cop_y": float((gy * fz).sum()) / fn if fn > 0 else float("nan"),
                 "fx": float(shear[0]), "fy": float(shear[1])}
        return sample, truth


def stance_pressure(phase: float, peak: float = 3.0e5) -> PressureField:
    """A walking-like plantar pressure at stance fraction ``phase`` (0 heel strike, 1 toe off).

    Heel blob fading out, forefoot blob fading in; a little lateral asymmetry.
    """
    w_heel = float(np.clip(1.0 - phase / 0.7, 0.0, 1.0))
    w_fore = float(np.clip((phase - 0.15) / 0.5, 0.0, 1.0))

    def field(x: FloatArray, y: FloatArray) -> FloatArray:
        heel = np.exp(-(((x - 0.045) / 0.028) ** 2) - ((y / 0.025) ** 2))
        fore = np.exp(-(((x - 0.19) / 0.04) ** 2) - (((y - 0.006) / 0.03) ** 2))
        mid = 0.15 * np.exp(-(((x - 0.12) / 0.05) ** 2) - (((y + 0.015) / 0.015) ** 2))
        out: FloatArray = peak * (w_heel * heel + w_fore * fore + 0.5 * (w_heel + w_fore) * mid)
        return out

    return field
