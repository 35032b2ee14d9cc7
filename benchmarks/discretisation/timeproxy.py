"""Measurement 2: time-domain g along the vehicle path, overall max and RMS error.

g(x = v t, xi = v (t - tau), tau) for lags tau <= 0.05 s, obtained from Im g-hat
with the imaginary-part inversion on ``FrequencyGrid.for_span(8000, 0.05, 2.5,
sigma)`` (g-hat scaled by EI as in the solver; v = 0.9 c_ph_min [m/s]). The
reference is the continuum g-hat at r = v tau exactly, inverted on the same grid.
Errors are max and RMS over (n, m) of |G - G_cont|, relative to max |G_cont|.

Variants per discretisation of ``disc.CASES``:
  solver  - nodal values with the solver's curvature-corrected bilinear interpolation
            in (x, xi) (re-implemented from kernels.gather_path), sampled over 64
            consecutive steps n (all fractional phases)
  modal   - the discrete modes at the real offset v tau / h (no interpolation error)
  hermite - FE only: the FE's own field N(x)^T G N(xi) (w and theta at the nodes)
Also the continuum sampled at the nodes with the solver rule (the interpolation
floor). interp.py imports the grid and the rules from here.

Run from the project root (about 9 s on the 2-core machine):

    OMP_NUM_THREADS=1 python3 benchmarks/discretisation/timeproxy.py [--out DIR]

With --out DIR it also saves the continuum path reference G_cont(tau) as DIR/Gc.npy.
"""

import numpy as np

import disc
import tee

T_SPAN = 0.05
grid = disc.FrequencyGrid.for_span(8000.0, T_SPAN, 2.5, disc.SIG)
dt = disc.NU.dt
M = int(round(T_SPAN / dt))
tau = dt * np.arange(M + 1)
Kg = grid.kernel(tau)  # (F, M+1)
s = grid.s
v = disc.V
NS = np.arange(100000, 100064)  # steps n (far from any end)
Gc = np.einsum("mf,fm->m", disc.g_cont(v * tau, s).imag, Kg)
peak = np.abs(Gc).max()


def print_header():
    """The grid and the continuum reference's peak."""
    df = grid.d_omega / 2 / np.pi
    print(
        f"grid: n_f={grid.n}, df={df:.2f} Hz, dt={dt:.3e} s, lags 0..{M}, v={v:.2f} m/s"
    )
    tau_pk = tau[np.argmax(np.abs(Gc))]
    print(f"continuum path peak {peak:.4e} at tau={tau_pk * 1e3:.2f} ms")


def path_corners(h):
    """(m, a0, al, b0, be): the lags and the lower nodes and fractions of the
    observer x = n delta and the source xi = (n - m) delta (node units) of the
    steps NS, as (len(NS), M + 1) arrays."""
    delta = v * dt / h
    m = np.arange(M + 1)[None, :]
    n = NS[:, None]
    x = n * delta + 0.0 * m
    xi = (n - m) * delta
    a0 = np.floor(x).astype(int)
    b0 = np.floor(xi).astype(int)
    return m, a0, x - a0, b0, xi - b0


def solver_rule(T, h):
    """The solver's rule on T[d, m], the table at integer offsets d >= 0 (uses |d|).

    Returns G of shape (len(NS), M+1).
    """
    m, a0, al, b0, be = path_corners(h)
    ca = 0.5 * al * (1 - al)
    cb = 0.5 * be * (1 - be)
    mm = np.broadcast_to(m, a0.shape)
    G = np.zeros(a0.shape)

    def t(d):
        return T[np.abs(d), mm]

    for da in (0, 1):
        for db in (0, 1):
            wa = al if da else 1 - al
            wb = be if db else 1 - be
            d = (a0 + da) - (b0 + db)
            val = t(d)
            corr = (ca + cb) * (t(d + 1) - 2 * val + t(d - 1))
            G += wa * wb * (val - corr)
    return G


def table(ghat_d):
    """Im ghat (D, F) -> time table (D, M+1)."""
    return ghat_d.imag @ Kg


def hermite_rule(S, h, kern=None):
    """The FE's own field N(alpha)^T G_{a-b} N(beta) along the path."""
    D = int(np.ceil(v * T_SPAN / h)) + 4
    dd = np.arange(-D - 2, D + 3)
    B = S.blocks(dd)  # (nd, F, 2, 2)
    kern = Kg if kern is None else kern
    TB = np.einsum("dfpq,fm->dpqm", B.imag, kern)  # (nd, 2, 2, M+1)
    m, a0, al, b0, be = path_corners(h)

    def shape(t):
        return [
            np.stack([1 - 3 * t**2 + 2 * t**3, h * (t - 2 * t**2 + t**3)]),
            np.stack([3 * t**2 - 2 * t**3, h * (-(t**2) + t**3)]),
        ]

    Na, Nb = shape(al), shape(be)
    mm = np.broadcast_to(m, a0.shape)
    G = np.zeros(a0.shape)
    for da in (0, 1):
        for db in (0, 1):
            d = (a0 + da) - (b0 + db) + D + 2
            for p in range(2):
                for q in range(2):
                    G += Na[da][p] * TB[d, p, q, mm] * Nb[db][q]
    return G


def modal_path(S, h):
    """Discrete modes at the real offset v tau / h (no interpolation)."""
    return np.einsum("mf,fm->m", S.g(v * tau / h).imag, Kg)


def main(out_dir=None):
    print_header()
    rows = []

    def err(G):
        return np.abs(G - Gc).max() / peak  # G: (n, m) or (m,)

    def rms(G):
        e = (G - Gc[None, :]) if G.ndim == 2 else (G - Gc)[None, :]
        return np.sqrt(np.mean(e**2)) / peak

    # interpolation floor: the continuum on the nodes
    for h in (0.05, 0.1, 0.2):
        D = int(np.ceil(v * T_SPAN / h)) + 4
        T = table(disc.g_cont(np.arange(D + 1) * h, s))
        G = solver_rule(T, h)
        rows.append(("continuum on nodes", h, "solver", err(G), rms(G)))
        print(rows[-1], flush=True)

    for name, h in disc.CASES:
        S = disc.make(name, h, s)
        D = int(np.ceil(v * T_SPAN / h)) + 4
        T = table(S.g(np.arange(D + 1)))
        G = solver_rule(T, h)
        rows.append((name, h, "solver", err(G), rms(G)))
        print(rows[-1], flush=True)
        if name == "FE":
            G = hermite_rule(S, h)
            rows.append((name, h, "hermite", err(G), rms(G)))
        else:
            Gm = modal_path(S, h)
            rows.append((name, h, "modal", err(Gm), rms(Gm)))
        print(rows[-1], flush=True)

    print(
        "\n| discretisation | h [m] | interpolation | max err / peak | rms err / peak |"
    )
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:.2e} | {r[4]:.2e} |")
    if out_dir is not None:
        np.save(out_dir / "Gc.npy", Gc)


if __name__ == "__main__":
    tee.run(__file__, __doc__, main)
