"""Measurement 2b: where the path error sits (lag ranges), and higher-order gathers.

Same path, grid and reference as timeproxy.py (whose grid, rules and reference it
imports). For the continuum on the nodes and each discretisation it prints the max
error |G - G_cont| / max |G_cont| (dimensionless) in the lag ranges tau in [0, 0.5),
[0.5, 2), [2, 10), [10, 50] ms, for the solver's interpolation rule and for
tensor-product Lagrange interpolation of the nodal tables in x and xi (4 and 6
points), plus the modal (interpolation-free) values and the FE's Hermite field. It
then repeats this for the rate dg/dt (the inversion with the rate kernel), relative
to the rate's own peak.

Run from the project root (about 25 s on the 2-core machine):

    OMP_NUM_THREADS=1 python3 benchmarks/discretisation/interp.py [--out DIR]
"""

import numpy as np

import disc
import tee
from timeproxy import (
    T_SPAN,
    Gc,
    Kg,
    grid,
    hermite_rule,
    modal_path,
    path_corners,
    peak,
    print_header,
    s,
    solver_rule,
    table,
    tau,
    v,
)

BANDS = [(0, 0.5e-3), (0.5e-3, 2e-3), (2e-3, 10e-3), (10e-3, 50.1e-3)]


# (scheme, h [m]) whose path rules are compared ("cont": the exact continuum on
# the nodes, which isolates the interpolation's own error)
RULE_CASES = [
    ("cont", 0.05),
    ("cont", 0.1),
    *(c for c in disc.CASES if c != ("FE", 0.2)),
]


def lagrange_rule(T, h, p):
    """Tensor-product Lagrange interpolation with 2p points in x and in xi.

    p = 1 linear, 2 cubic, 3 quintic; T[d, m] is the table at integer offsets |d|.
    """
    m, a0, al, b0, be = path_corners(h)
    nodes = np.arange(-p + 1, p + 1)

    def basis(t, i):
        out = np.ones_like(t)
        for j in nodes:
            if j != i:
                out = out * (t - j) / (i - j)
        return out

    mm = np.broadcast_to(m, a0.shape)
    G = np.zeros(a0.shape)
    for i in nodes:
        Li = basis(al, i)
        for j in nodes:
            G += Li * basis(be, j) * T[np.abs((a0 + i) - (b0 + j)), mm]
    return G


def band_errors(G, ref=None, pk=None):
    """Max |G - ref| / pk over n, per lag range of BANDS."""
    ref = Gc if ref is None else ref
    pk = peak if pk is None else pk
    G = np.atleast_2d(G)
    e = np.abs(G - ref[None, :]).max(0) / pk
    return [e[(tau >= lo) & (tau < hi)].max() for lo, hi in BANDS]


def print_table_head():
    bands = (f"tau in [{lo * 1e3:g},{hi * 1e3:.3g}) ms" for lo, hi in BANDS)
    print("| discretisation | h | interpolation | " + " | ".join(bands) + " | all |")
    print("|---|---|---|" + "---|" * (len(BANDS) + 1))


def print_row(name, h, label, b):
    cells = " | ".join(f"{x:.1e}" for x in b)
    print(f"| {name} | {h} | {label} | {cells} | {max(b):.1e} |", flush=True)


def nodal(name, h):
    """g-hat at the nodes 0..D of a scheme, or of the continuum ("cont")."""
    D = int(np.ceil(v * T_SPAN / h)) + 6
    dn = np.arange(D + 1)
    return disc.g_cont(dn * h, s) if name == "cont" else disc.make(name, h, s).g(dn)


def main(out_dir=None):
    print_header()
    print(
        "max error / peak per lag range (ms): "
        + ", ".join(f"[{lo * 1e3:g},{hi * 1e3:.3g})" for lo, hi in BANDS)
    )
    print_table_head()
    for name, h in RULE_CASES:
        T = table(nodal(name, h))
        for label, G in (
            ("solver", solver_rule(T, h)),
            ("Lagrange-4 (cubic)", lagrange_rule(T, h, 2)),
            ("Lagrange-6 (quintic)", lagrange_rule(T, h, 3)),
        ):
            print_row(name, h, label, band_errors(G))
        if name == "FE":
            b = band_errors(hermite_rule(disc.make(name, h, s), h))
            print_row(name, h, "FE Hermite field (w, theta)", b)
        elif name != "cont":
            b = band_errors(modal_path(disc.make(name, h, s), h))
            print_row(name, h, "modal (no interpolation)", b)
    b = band_errors(hermite_rule(disc.make("FE", 0.2, s), 0.2))
    print_row("FE", 0.2, "FE Hermite field (w, theta)", b)

    # the rate dg/dt at fixed x (green.sine_kernels), solver rule vs Lagrange-6
    om = grid.omega[:, None]
    decay = grid.weights[:, None] * np.exp(disc.SIG * tau)[None, :]
    Kt = disc.SIG * Kg + om * decay * np.cos(om * tau[None, :])
    Gct = np.einsum("mf,fm->m", disc.g_cont(v * tau, s).imag, Kt)
    pkt = np.abs(Gct).max()
    print("\nrate dg/dt (same inversion with the rate kernel), error / its peak")
    print_table_head()
    for name, h in [c for c in RULE_CASES if c != ("FD2", 0.1)]:
        Tt = nodal(name, h).imag @ Kt
        for label, G in (
            ("solver", solver_rule(Tt, h)),
            ("Lagrange-6 (quintic)", lagrange_rule(Tt, h, 3)),
        ):
            print_row(name, h, label, band_errors(G, Gct, pkt))
    for h in (0.1, 0.2):
        b = band_errors(hermite_rule(disc.make("FE", h, s), h, Kt), Gct, pkt)
        print_row("FE", h, "FE Hermite field (w, theta)", b)


if __name__ == "__main__":
    tee.run(__file__, __doc__, main)
