"""Compiled covariance steps of the slip EKF (seed ch. 5.3.3), with their numpy references.

The slip EKF runs once per IMU sample of a stance at 1 kHz per leg. Its matrices are 4x4
(state [x_s, xdot_s, q1, q2]) and 3x4 (the measurements (5.8)-(5.10)), so numpy spends its
time in per-call overhead: the predict + gate + Joseph update took ~26 us per sample, 37 %
of the slip_detector's LegImu callback. The same arithmetic compiled with numba takes
~5 us. The Mahalanobis gate between the two halves stays in Python (SlipEKF.step), so the
kernels are split there:

* :func:`predict_gate`: P <- F P F^T + Q (when predicting), S = H P H^T + R, S^-1 (closed
  form of a 3x3 inverse, which is what the gate needs), innovation nu = z - h, and the
  normalised innovation squared nu^T S^-1 nu;
* :func:`apply_update`: K = P H^T S^-1, x <- x + K nu, P <- (I - K H) P (I - K H)^T + K R K^T
  (Joseph form, as filterpy's ExtendedKalmanFilter.update), R diagonal.

:func:`predict_gate_reference` and :func:`apply_update_reference` are the numpy code the
kernels replace; the tests hold the kernels to them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np

from slip_detection.core.slip_model import FloatArray

Fn = TypeVar("Fn", bound=Callable[..., Any])
#: I_4 of the Joseph form; numba freezes a global array into the kernel (no allocation per
#: sample)
_EYE4 = np.eye(4)


def _njit(fn: Fn) -> Fn:
    """``numba.njit(cache=True)``, keeping the function's type for mypy.

    No fastmath: the gate compares the NIS with a threshold, so the results must not depend on
    how LLVM reassociates the sums.
    """
    return cast(Fn, numba.njit(cache=True)(fn))


@_njit
def predict_gate(P: FloatArray, F: FloatArray, Q: FloatArray, H: FloatArray, h: FloatArray,
                 z: FloatArray, r_diag: FloatArray, predict: bool, PHT: FloatArray,
                 S_inv: FloatArray, innovation: FloatArray) -> tuple[float, bool]:
    """Predict the covariance (``predict``) and compute the gate's statistics.

    Writes P (in place, when predicting), PHT = P H^T, S_inv and the innovation; returns
    (NIS, True), or (inf, False) when S is singular or not finite (the gate then rejects).
    """
    if predict:
        P[:, :] = F @ P @ F.T + Q
    PHT[:, :] = P @ H.T
    S = H @ PHT
    for i in range(3):
        S[i, i] += r_diag[i]
    a, b, c = S[0, 0], S[0, 1], S[0, 2]
    d, e, f = S[1, 0], S[1, 1], S[1, 2]
    g, hh, k = S[2, 0], S[2, 1], S[2, 2]
    c00, c01, c02 = e * k - f * hh, f * g - d * k, d * hh - e * g  # cofactors of row 0
    det = a * c00 + b * c01 + c * c02
    for i in range(3):
        innovation[i] = z[i] - h[i]
    if det == 0.0 or not math.isfinite(det):
        return math.inf, False
    inv = 1.0 / det
    S_inv[0, 0], S_inv[0, 1], S_inv[0, 2] = c00 * inv, (c * hh - b * k) * inv, (b * f - c * e) * inv
    S_inv[1, 0], S_inv[1, 1], S_inv[1, 2] = c01 * inv, (a * k - c * g) * inv, (c * d - a * f) * inv
    S_inv[2, 0], S_inv[2, 1], S_inv[2, 2] = c02 * inv, (b * g - a * hh) * inv, (a * e - b * d) * inv
    nis = 0.0
    for i in range(3):
        for j in range(3):
            nis += innovation[i] * S_inv[i, j] * innovation[j]
    return nis, math.isfinite(nis)


@_njit
def apply_update(x: FloatArray, P: FloatArray, PHT: FloatArray, S_inv: FloatArray,
                 H: FloatArray, innovation: FloatArray, r_diag: FloatArray) -> None:
    """The Joseph-form update of x and P (in place) with the gain K = P H^T S^-1."""
    K = PHT @ S_inv
    x += K @ innovation
    I_KH = _EYE4 - K @ H
    P[:, :] = I_KH @ P @ I_KH.T + (K * r_diag) @ K.T


def predict_gate_reference(P: FloatArray, F: FloatArray, Q: FloatArray, H: FloatArray,
                           h: FloatArray, z: FloatArray, r_diag: FloatArray, predict: bool
                           ) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray,
                                      float]:
    """Numpy reference of :func:`predict_gate`: (P, PHT, S_inv or None, innovation, NIS)."""
    if predict:
        P = F @ P @ F.T + Q
    PHT = P @ H.T
    S = H @ PHT + np.diag(r_diag)
    try:
        S_inv: FloatArray | None = np.asarray(np.linalg.inv(S), dtype=np.float64)
    except np.linalg.LinAlgError:
        S_inv = None
    innovation = z - h
    nis = math.inf if S_inv is None else float(innovation @ S_inv @ innovation)
    return P, PHT, S_inv, innovation, nis


def apply_update_reference(x: FloatArray, P: FloatArray, PHT: FloatArray, S_inv: FloatArray,
                           H: FloatArray, innovation: FloatArray, r_diag: FloatArray
                           ) -> tuple[FloatArray, FloatArray]:
    """Numpy reference of :func:`apply_update`: (x, P)."""
    K = PHT @ S_inv
    I_KH = np.eye(4) - K @ H
    return x + K @ innovation, I_KH @ P @ I_KH.T + (K * r_diag) @ K.T


def warm_up() -> None:
    """Compile (or load from numba's cache) both kernels now, not at the first heel strike."""
    P, F, Q = np.eye(4), np.eye(4), np.zeros((4, 4))
    H, h, z, r = np.zeros((3, 4)), np.zeros(3), np.zeros(3), np.ones(3)
    PHT, S_inv, innovation = np.zeros((4, 3)), np.zeros((3, 3)), np.zeros(3)
    predict_gate(P, F, Q, H, h, z, r, True, PHT, S_inv, innovation)
    apply_update(np.zeros(4), P, PHT, S_inv, H, innovation, r)
