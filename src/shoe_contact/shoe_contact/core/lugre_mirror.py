"""Mirror-symmetric half of a LuGre/beam network (issue 5 s6): the fingertip at half the cost.

The fingertip experiment of seed ch. 3.4 is symmetric about the sliding axis: a circular
patch, the axisymmetric Fig. 3.4 load, sliding along x, and a beam grid symmetric about
y = 0 (rows at y = ±a/2, ±3a/2, ...; no beam on the axis). A state that is mirror-symmetric,

    u_x(x, -y) = u_x(x, y),  u_y(x, -y) = -u_y(x, y)   (the same for v and z),

stays so under (3.1)-(3.9) with a drive ṡ = [ṡ_x, 0]: the springs (3.4), the bending (3.3)
and the local friction law (3.7)-(3.8) all commute with the reflection R = diag(1, -1)
applied to every beam and the beam permutation y -> -y. So the y >= 0 half carries all the
information. With P the 2N x 2N_h map from the half state to the full one (upper beams:
identity, lower beams: R of their mirror image), the half network's spring operator is

    K_h = (K P)[upper rows] = K_UU + K_UL Π R

(Π: lower beam -> its mirror image). It is symmetric (P^T K P = 2 K_h by the mirror symmetry
of K). A spring across the axis couples a beam with its own mirror image: the vertical spring
of the y = a/2 row between (x, a/2) and (x, -a/2) becomes the diagonal block diag(0, 2 k_e)
(the spring stretches by 2 u_y), a diagonal spring between (x, a/2) and (x ± a, -a/2) a
coupling of two upper beams through R. Everything else (per-beam mass, σ0, σ1, σ2, μ, loads)
is the full network's, taken at the upper beams.

The half network is an ordinary :class:`VerletLugreNetwork` on K_h, at the full network's
step (``h_max`` of the full network, so that both integrate the same discrete system).
:class:`MirroredLugreNetwork` wraps it with the full network's read-out (u, v, z, friction,
impulse and slip state of all N beams, expanded by the symmetry), so ``run_fingertip`` and
the benches read it like the full one.

What the symmetry cannot give (measured, docs/shoe_contact.md "Session 6"): the full network's
symmetric state is dynamically unstable in partial slip. A round-off asymmetry of 1e-14 grows
~1e7-fold per 0.1 s from ~0.12 s on (every scheme and step: implicit kicks at 0.19 and 0.094,
explicit kicks at 0.047) and saturates at 2-4 % of u_x by ~0.4 s; the full network then runs
slightly asymmetric (the two centre rows differ by 2-3 %, F_y ~ 1e-2 N). The half model is the
symmetric solution: equal to the full one to round-off until the asymmetry grows (tests), and
statistically equal in the stick-slip figures after that.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.geometry import BoolArray, FloatArray, IntArray
from shoe_contact.core.lugre import LugreParams
from shoe_contact.core.lugre_verlet import RunningIn, VerletLugreNetwork, spring_edges


def mirror_map(x: FloatArray, y: FloatArray, tol: float = 1e-9) -> tuple[IntArray, IntArray]:
    """Beams of the upper half (y > 0) and every beam's mirror image across y = 0.

    Returns:
        upper: (N_h,) indices of the beams with y > 0 (in their order);
        mirror: (N,) index of the beam at (x, -y) of every beam.

    Raises:
        ModelParameterError: a beam lies on the axis (|y| <= tol, its u_y would be
            constrained: not supported) or has no mirror image within ``tol``.
    """
    xa = np.asarray(x, dtype=float)
    ya = np.asarray(y, dtype=float)
    if xa.shape != ya.shape or xa.ndim != 1:
        raise ModelParameterError("mirror_map needs two (N,) coordinate arrays")
    if np.any(np.abs(ya) <= tol):
        raise ModelParameterError("a beam lies on the mirror axis y = 0; the half model "
                                  "needs a grid with no row on the axis (even row count)")
    d2 = (xa[:, None] - xa[None, :]) ** 2 + (ya[:, None] + ya[None, :]) ** 2
    mirror = np.argmin(d2, axis=1)
    if np.any(d2[np.arange(xa.size), mirror] > tol**2):
        raise ModelParameterError("the beam grid is not symmetric about y = 0")
    upper = np.flatnonzero(ya > 0.0).astype(np.int64)
    return upper, mirror.astype(np.int64)


def half_stiffness(stiffness: sp.spmatrix, upper: IntArray, mirror: IntArray,
                   rtol: float = 1e-9) -> sp.csr_matrix:
    """K_h = (K P)[upper rows] of the module docstring (2 N_h x 2 N_h, symmetric).

    Raises:
        ModelParameterError: K is not mirror-symmetric (then K_h is not symmetric either).
    """
    k = sp.csr_matrix(stiffness)
    n = k.shape[0] // 2
    pos = -np.ones(n, dtype=np.int64)
    pos[upper] = np.arange(upper.size)
    lower = pos < 0
    half_of = np.where(lower, pos[mirror], pos)  # half index of every full beam
    sign_y = np.where(lower, -1.0, 1.0)
    rows = np.concatenate([2 * np.arange(n), 2 * np.arange(n) + 1])
    cols = np.concatenate([2 * half_of, 2 * half_of + 1])
    vals = np.concatenate([np.ones(n), sign_y])
    p = sp.csr_matrix((vals, (rows, cols)), shape=(2 * n, 2 * upper.size))
    up_rows = np.sort(np.concatenate([2 * upper, 2 * upper + 1]))
    kh = sp.csr_matrix((k @ p)[up_rows])
    kh.eliminate_zeros()
    scale = float(np.abs(kh.data).max()) if kh.nnz else 1.0
    asym = abs(kh - kh.T)
    if asym.nnz and float(asym.max()) > rtol * scale:
        raise ModelParameterError("the spring operator is not mirror-symmetric about y = 0")
    out: sp.csr_matrix = sp.csr_matrix(0.5 * (kh + kh.T))
    return out


def mirror_spring_edges(stiffness: sp.spmatrix, upper: IntArray, mirror: IntArray,
                        ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray]:
    """The half network's spring edges for the compiled kernel (``VerletLugreNetwork`` edges).

    From the full network's springs (``spring_edges``: pairs a < b with a symmetric block C):

    * both beams upper: the same edge between their half indices, sign +1;
    * both lower: dropped (the mirror image of an upper pair);
    * across the axis, a upper and b = mirror(a): the spring stretches by u_a - R u_a, so
      F_a = -C (I - R) u_a joins a's diagonal block (C (I - R) = diag(0, 2 C_yy): a spring
      across the axis is vertical, C_xy = 0);
    * across the axis, a upper and b lower with k = mirror(b) != a: a ghost edge (a, k) of
      sign -1, d = u_a - R u_k, F_a -= C d and F_k += R C d (the force of the mirror spring
      (k, mirror(a)), whose block is R C R); the mirror spring itself is dropped.

    Returns:
        i, j (E_h,), c (E_h, 3) [C_xx, C_xy, C_yy], r (N_h, 3) residual diagonal blocks and
        the y sign (E_h,) of every edge, in half-network indices.
    """
    ei, ej, ec, rd = spring_edges(stiffness)
    n = rd.shape[0]
    pos = -np.ones(n, dtype=np.int64)
    pos[upper] = np.arange(upper.size)
    r_h = rd[upper].copy()
    out_i: list[int] = []
    out_j: list[int] = []
    out_c: list[FloatArray] = []
    out_s: list[float] = []
    for a, b, c in zip(ei.tolist(), ej.tolist(), ec, strict=True):
        if pos[a] < 0 and pos[b] < 0:
            continue
        if pos[a] >= 0 and pos[b] >= 0:
            out_i.append(int(pos[a]))
            out_j.append(int(pos[b]))
            out_c.append(c)
            out_s.append(1.0)
            continue
        up, lo = (a, b) if pos[a] >= 0 else (b, a)
        k = int(mirror[lo])
        if k == up:
            if abs(c[1]) > 1e-12 * max(abs(c[0]), abs(c[2]), 1e-300):
                raise ModelParameterError("a spring across the mirror axis is not vertical")
            r_h[pos[up], 2] += 2.0 * c[2]
            continue
        if up > k:  # the mirror spring (k, mirror(up)) gives the same ghost edge
            continue
        out_i.append(int(pos[up]))
        out_j.append(int(pos[k]))
        out_c.append(c)
        out_s.append(-1.0)
    return (np.array(out_i, dtype=np.int64), np.array(out_j, dtype=np.int64),
            np.array(out_c, dtype=float).reshape(-1, 3), r_h, np.array(out_s))


class MirroredLugreNetwork:
    """A :class:`VerletLugreNetwork` integrated on its y >= 0 half (module docstring).

    Exposes what :func:`shoe_contact.core.fingertip.run_fingertip` reads of the full network
    (u, v, z, s, time, friction, friction_prev, impulse, f_z, p, n, K, distance, running_in,
    implicit_friction, h_max, advance, take_impulse, slipping, coefficients, total_friction,
    deformation), all over the N beams of the full patch, expanded by the symmetry.
    ``half`` is the integrated network (N_h beams).
    """

    def __init__(self, stiffness: sp.spmatrix, params: LugreParams, f_z: FloatArray,
                 x: FloatArray, y: FloatArray, step_factor: float = 0.75,
                 running_in: RunningIn | None = None, implicit_friction: bool = False,
                 compiled: bool = True, kick_updates: int | None = None) -> None:
        """Build the half network of the full one on ``stiffness`` with loads ``f_z``.

        Args:
            stiffness: 2N x 2N spring operator of the full patch (mirror-symmetric).
            params: per-beam parameters of the full network.
            f_z: (N,) [N] normal loads of the full patch (mirror-symmetric).
            x: (N,) [m] beam centres along the sliding axis.
            y: (N,) [m] beam centres across it (mirror axis y = 0).
            step_factor: as :class:`VerletLugreNetwork`; the step is the full network's.
            running_in: as :class:`VerletLugreNetwork`.
            implicit_friction: must be True (the kernel with mirror edges).
            compiled: as :class:`VerletLugreNetwork`.
            kick_updates: as :class:`VerletLugreNetwork` (None: its default).

        Raises:
            ModelParameterError: asymmetric grid, operator or load, or a beam on the axis.
        """
        fz = np.asarray(f_z, dtype=float)
        upper, mirror = mirror_map(x, y)
        if fz.shape != (mirror.size,) or not np.allclose(fz, fz[mirror], rtol=1e-9,
                                                         atol=1e-12 * float(fz.max())):
            raise ModelParameterError("the normal load is not mirror-symmetric about y = 0")
        self.K = sp.csr_matrix(stiffness)
        self.n = mirror.size
        self.upper = upper
        self.mirror = mirror
        pos = -np.ones(self.n, dtype=np.int64)
        pos[upper] = np.arange(upper.size)
        lower = pos < 0
        #: half-network index of every full beam, and the sign of its y components
        self.half_index = np.where(lower, pos[mirror], pos)
        self.sign_y = np.where(lower, -1.0, 1.0)
        full = VerletLugreNetwork(self.K, params, fz, step_factor=step_factor,
                                  running_in=running_in, implicit_friction=implicit_friction,
                                  compiled=False)
        if not implicit_friction:
            raise ModelParameterError("the mirrored network runs the implicit friction kicks "
                                      "only (implicit_friction=True)")
        self.half = VerletLugreNetwork(half_stiffness(self.K, upper, mirror), params,
                                       fz[upper], step_factor=step_factor,
                                       running_in=running_in,
                                       implicit_friction=implicit_friction, compiled=compiled,
                                       edges=mirror_spring_edges(self.K, upper, mirror),
                                       kick_updates=kick_updates)
        # the full network's step (its λ_max may sit in the antisymmetric modes): both then
        # integrate the same discrete system
        self.half.h_max = full.h_max
        self.h_max = full.h_max
        self.omega_max = full.omega_max
        self.p = params
        self.running_in = running_in
        self.implicit_friction = bool(implicit_friction)
        self.f_z = self._even(self.half.f_z)

    def _even(self, a: FloatArray) -> FloatArray:
        out: FloatArray = a[self.half_index].copy()
        return out

    def _vector(self, a: FloatArray) -> FloatArray:
        """(N_h, 2) -> (N, 2): x even, y odd in y."""
        out: FloatArray = a[self.half_index].copy()
        out[:, 1] *= self.sign_y
        return out

    def advance(self, duration: float, s_dot: FloatArray, max_steps: int | None = None) -> int:
        """Integrate the half network (ṡ_y must be 0: the symmetry needs a drive along x).

        Returns the step count of the half network (the full network's for the same
        duration). Raises ModelParameterError for ṡ_y != 0.
        """
        sd = np.asarray(s_dot, dtype=float).reshape(2)
        if sd[1] != 0.0:
            raise ModelParameterError("the mirrored network needs a drive along x (s_dot_y 0)")
        return self.half.advance(duration, sd, max_steps)

    @property
    def newton_updates(self) -> int:
        """Newton updates of the half network's implicit kicks."""
        return self.half.newton_updates

    @property
    def kicks(self) -> int:
        """Local implicit kicks of the half network."""
        return self.half.kicks

    @property
    def time(self) -> float:
        """[s] simulated time."""
        return self.half.time

    @property
    def s(self) -> FloatArray:
        """[m] drive position (a view of the half network's)."""
        return self.half.s

    @property
    def u(self) -> FloatArray:
        """(N, 2) [m] tip displacements (a copy)."""
        return self._vector(self.half.u)

    @property
    def v(self) -> FloatArray:
        """(N, 2) [m/s] tip velocities (a copy)."""
        return self._vector(self.half.v)

    @property
    def z(self) -> FloatArray:
        """(N, 2) [m] bristle deflections (a copy)."""
        return self._vector(self.half.z)

    @property
    def friction(self) -> FloatArray:
        """(N, 2) [N] f_f of (3.7b) now."""
        return self._vector(self.half.friction)

    @property
    def friction_prev(self) -> FloatArray:
        """(N, 2) [N] f_f at the end of the previous ``advance``."""
        return self._vector(self.half.friction_prev)

    @property
    def impulse(self) -> FloatArray:
        """(N, 2) [N s] ∫ f_f dt since the last ``take_impulse`` (a copy)."""
        return self._vector(self.half.impulse)

    @property
    def distance(self) -> FloatArray:
        """(N,) [m] sliding distance of every beam (a copy)."""
        return self._even(self.half.distance)

    def take_impulse(self) -> FloatArray:
        """Return ∫ f_f dt per beam (N, 2) since the last call and reset it."""
        return self._vector(self.half.take_impulse())

    def slipping(self) -> BoolArray:
        """(N,) Remark 3.1 slip state of every beam."""
        out: BoolArray = self.half.slipping()[self.half_index]
        return out

    def coefficients(self) -> tuple[FloatArray, FloatArray]:
        """(μ_S, μ_C) of every beam now."""
        mu_s, mu_c = self.half.coefficients()
        return self._even(mu_s), self._even(mu_c)

    @property
    def total_friction(self) -> FloatArray:
        """[N] Σ f_f^i over the full patch (y component 0 by the symmetry)."""
        out: FloatArray = self.friction.sum(axis=0)
        return out

    @property
    def deformation(self) -> FloatArray:
        """[m] bending deflection l_i = u_i - s of every beam."""
        out: FloatArray = self.u - self.s[None, :]
        return out
