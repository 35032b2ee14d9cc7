"""Finite-difference beam operator with exact non-reflective ends, batched over s.

The computational domain [0, L] has nodes x_n = n h, n = 0..N. Row n of the operator
is the O(h^2) central-difference form of Eq. (14),

    w'''' + (rho s^2 + c_n s + k_n) w = f,

with the ghost nodes of the end stencils eliminated through the decaying modes of
the discrete semi-infinite domains (`closure`), so that the domain is an exact
window into the infinite finite-difference beam: no end reflects, and a nodal load
is f_n = (load per unit length) on every node, the end nodes included. The matrix
is complex symmetric and pentadiagonal. It is stored as five diagonals of shape
(N+1, F), one column per Laplace variable s_f, so that the banded factorisation runs
once for all frequencies (numpy vectorises over F; scipy's solve_banded handles one
matrix per call).

Scaled units (by EI): rho [s^2/m^4], c [s/m^4], k [1/m^4].
"""

from __future__ import annotations

import numpy as np

from .closure import end_load, end_rows, end_sums
from .dispersion import wavenumber


class BeamOperator:
    """Dynamic-stiffness matrices A(s) of the computational domain."""

    def __init__(self, h, rho, c_nodes, k_nodes, c_left, k_left, c_right, k_right):
        self.h = float(h)
        self.rho = float(rho)
        self.c = np.asarray(c_nodes, dtype=float)
        self.k = np.asarray(k_nodes, dtype=float)
        self.n = self.c.size  # N + 1 nodes
        if self.n < 6:
            raise ValueError("the computational domain needs at least 6 nodes")
        self.left = (float(c_left), float(k_left))
        self.right = (float(c_right), float(k_right))

    def nodes(self, start: int, stop: int) -> BeamOperator:
        """The operator of the nodes start..stop (closed by the same sides' exact
        ends): equal to this one's wherever the nodes cut off carry their side's
        foundation and nothing drives them (`closure`)."""
        if start == 0 and stop == self.n - 1:
            return self
        sl = slice(start, stop + 1)
        return BeamOperator(
            self.h, self.rho, self.c[sl], self.k[sl], *self.left, *self.right
        )

    def wavenumbers(self, s):
        """(k_l, k_r): fourth-root wavenumbers of the two semi-infinite domains."""
        cl, kl = self.left
        cr, kr = self.right
        return wavenumber(s, self.rho, cl, kl), wavenumber(s, self.rho, cr, kr)

    def side_lam(self, s):
        """(lam_l, lam_r) = rho s^2 + c s + k of the two semi-infinite domains."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        return tuple(self.rho * s * s + c * s + k for c, k in (self.left, self.right))

    def end_sums(self, s):
        """((S, P) left, (S, P) right) of the decaying FD modes (`closure`)."""
        return tuple(end_sums(lam, self.h) for lam in self.side_lam(s))

    def diagonals(self, s):
        """Diagonals (offsets 2, 1, 0), each (N+1, F), of A(s) for s of shape (F,)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        h4 = self.h**4
        n, F = self.n, s.size
        lam = self.rho * s * s + np.multiply.outer(self.c, s) + self.k[:, None]
        d0 = (6.0 / h4 + lam).astype(complex)
        d1 = np.full((n, F), -4.0 / h4, dtype=complex)  # d1[i] = A[i, i+1]
        d2 = np.full((n, F), 1.0 / h4, dtype=complex)  # d2[i] = A[i, i+2]
        d1[-1] = 0.0
        d2[-2:] = 0.0
        for end, (S, P) in enumerate(self.end_sums(s)):
            a00, a01, a11 = end_rows(S, P, self.h)
            i0, i1 = (0, 1) if end == 0 else (n - 1, n - 2)
            d0[i0] = a00 + lam[i0]
            d0[i1] = a11 + lam[i1]
            d1[0 if end == 0 else n - 2] = a01
        # symmetric (closure.end_rows): the sub-diagonals equal the super-diagonals,
        # so only these three are stored
        return d2, d1, d0

    def end_rhs(self, s, left=None, right=None):
        """Right-hand-side vectors (N+1, F) of particular solutions outside the ends.

        left = (p_-2, p_-1, p_0, p_1), each (F,): a particular solution of the left
        domain's rows with their load (e.g. its initial conditions), at the two
        ghosts and the two end nodes; right = (p_N+2, p_N+1, p_N, p_N-1) likewise
        for the right domain (mirrored order). See `closure.end_load`.
        """
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        out = np.zeros((self.n, s.size), dtype=complex)
        (Sl, Pl), (Sr, Pr) = self.end_sums(s)
        if left is not None:
            r0, r1 = end_load(Sl, Pl, left, self.h)
            out[0] += r0
            out[1] += r1
        if right is not None:
            r0, r1 = end_load(Sr, Pr, right, self.h)
            out[-1] += r0
            out[-2] += r1
        return out

    def dense(self, s):
        """Dense A(s) for one s (tests and the reference implementation)."""
        d2, d1, d0 = (a[:, 0] for a in self.diagonals(np.array([s])))
        return (
            np.diag(d0)
            + np.diag(d1[:-1], 1)
            + np.diag(d1[:-1], -1)
            + np.diag(d2[:-2], 2)
            + np.diag(d2[:-2], -2)
        )


class SymmetricBandLU:
    """LDL^T-type factorisation A = L U (no pivoting) of complex-symmetric
    pentadiagonal matrices, batched over the last axis (frequencies); the loops are
    compiled (`kernels.band_factor`, `kernels.band_solve`).

    L is unit lower triangular with sub-diagonals l1, l2; U = D L^T with D = u0.
    No pivoting is safe here: A(s) = K + (rho s^2 + c s + k) with Im(c s) != 0 keeps
    the pivots away from zero; `pivot_ratio` reports the smallest |u0|/|A_ii|.
    """

    def __init__(self, d2, d1, d0):
        from .kernels import band_factor, in_blocks

        n, F = d0.shape
        u0 = np.empty((n, F), dtype=complex)
        l1 = np.zeros((n + 2, F), dtype=complex)  # l1[i] = L[i, i-1]
        l2 = np.zeros((n + 2, F), dtype=complex)  # l2[i] = L[i, i-2]
        u1 = np.zeros((n + 1, F), dtype=complex)  # U[i, i+1]
        d2, d1, d0 = (np.ascontiguousarray(a, dtype=complex) for a in (d2, d1, d0))
        in_blocks(band_factor, F, d2, d1, d0, l1, l2, u0, u1)
        self.n, self.F = n, F
        self.u0, self.u1, self.u2, self.l1, self.l2 = u0, u1, d2, l1, l2
        self._d0 = d0

    @property
    def pivot_ratio(self) -> float:
        """The smallest |u0| / |A_ii| (computed when asked: a diagnostic)."""
        return float(np.min(np.abs(self.u0) / np.abs(self._d0)))

    def solve(self, b):
        """Solve A x = b for b of shape (N+1, F) (one right-hand side per frequency)."""
        from .kernels import band_solve, in_blocks

        x = np.empty((self.n, self.F), dtype=complex)
        in_blocks(
            band_solve,
            self.F,
            self.l1,
            self.l2,
            self.u0,
            self.u1,
            self.u2,
            np.ascontiguousarray(b, dtype=complex),
            x,
        )
        return x

    def inverse_band(self, width, out=None):
        """Lower band Z[p + d, p], d = -2..width, of Z = A^{-1} (Takahashi recursion).

        For symmetric A = L D L^T, Z L = U^{-1} gives, column by column from the right,
            Z[p+d, p] = -(l1[p+1] Z[p+d, p+1] + l2[p+2] Z[p+d, p+2]),  d >= 1,
            Z[p, p] = 1/u0[p] - l1[p+1] Z[p+1, p] - l2[p+2] Z[p+2, p],
        which only involves entries nearer the diagonal, so a band of any width is
        exact without the rest of the inverse. The recursion runs in the decaying
        direction of the rows of A^{-1}, hence it is stable.

        Returns E of shape (width + 3, N+1, F): E[d + 2, p] = Z[p + d, p] (zero where
        p + d is outside 0..N); the two upper offsets use the symmetry Z = Z^T.
        """
        n, F = self.n, self.F
        W = int(width)
        lo = np.zeros((n + 2, W + 1, F), dtype=complex)  # lo[p, d] = Z[p+d, p]
        l1, l2, u0 = self.l1, self.l2, self.u0
        inv_u0 = 1.0 / u0
        tmp = np.empty((W, F), dtype=complex)
        for p in range(n - 1, -1, -1):
            a, b = l1[p + 1], l2[p + 2]
            # Z[p+d, p+1] for d = 1..W is lo[p+1, d-1]
            np.multiply(lo[p + 1, :W], a, out=tmp)
            # Z[p+d, p+2]: d = 1 -> Z[p+1, p+2] = lo[p+1, 1]; d >= 2 -> lo[p+2, d-2]
            tmp[0] += b * lo[p + 1, 1] if W >= 1 else 0.0
            tmp[1:] += b * lo[p + 2, : W - 1]
            np.negative(tmp, out=lo[p, 1:])
            lo[p, 0] = inv_u0[p] - a * lo[p, 1] - b * lo[p, 2]
        if out is None:
            out = np.zeros((W + 3, n, F), dtype=complex)
        out[2:] = lo[:n].transpose(1, 0, 2)
        # upper offsets: Z[p-1, p] = Z[p, p-1] = lo[p-1, 1]; Z[p-2, p] = lo[p-2, 2]
        out[1, 1:] = lo[: n - 1, 1]
        out[0, 2:] = lo[: n - 2, 2]
        return out
