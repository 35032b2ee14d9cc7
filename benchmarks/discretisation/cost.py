"""Measurement 3: cost proxies per metre of track, relative to FD2 at h = 0.05 m.

Pure arithmetic, no solver run. Per metre of track:

* unknowns/m n; diagonals of A (bw = 2p + 1, p the half bandwidth in unknowns);
* factorisation ~ n p^2 (banded LU/LDL^T) and n bw^2 (the brief's proxy);
* inverse band (Takahashi recursion, per frequency) ~ columns x offsets x p, with
  offsets = lag reach / h (in unknowns for the FE);
* sine-sum rows per lag and column: 6 for the solver's rule (d = D-2..D+3), 11 for a
  6-point tensor interpolation (D-5..D+5), 4 tables (w/theta pairs) x 3 offsets for
  the FE's Hermite field.

Run from the project root (well under 1 s):

    python3 benchmarks/discretisation/cost.py [--out DIR]
"""

import tee

ROWS = [
    # name, h [m], unknowns per node, half bandwidth p,
    # rows per lag (solver rule, better rule)
    ("FD2 (today)", 0.05, 1, 2, 6, None),
    ("FD2", 0.1, 1, 2, 6, 11),
    ("FD4 (7-pt)", 0.1, 1, 3, 6, 11),
    ("FD6 (9-pt)", 0.1, 1, 4, 6, 11),
    ("C4 / C6 (5-pt + mass stencil)", 0.1, 1, 2, 6, 11),
    ("FE Hermite", 0.1, 2, 3, 6, 12),
    ("FE Hermite", 0.2, 2, 3, 6, 12),
]


def main(out_dir=None):
    base = None
    print(
        "| scheme | h [m] | unknowns/m | diagonals | n p^2 | ratio | n bw^2 | ratio "
        "| inverse band n (n/h) p | ratio | sine sums (solver rule / better rule) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, h, u, p, r1, r2 in ROWS:
        n = u / h
        bw = 2 * p + 1
        fac, fac2 = n * p * p, n * bw * bw
        inv = n * n * p  # columns/m x offsets per metre of reach x p
        cols = 1 / h  # source columns (nodes) per metre
        sine1, sine2 = cols * r1, (cols * r2 if r2 else None)
        if base is None:
            base = (fac, fac2, inv, sine1)
        s2 = f"{sine2 / base[3]:.2f}" if sine2 else "-"
        print(
            f"| {name} | {h} | {n:.0f} | {bw} "
            f"| {fac:.0f} | {fac / base[0]:.2f} | {fac2:.0f} | {fac2 / base[1]:.2f} "
            f"| {inv:.0f} | {inv / base[2]:.2f} | {sine1 / base[3]:.2f} / {s2} |"
        )


if __name__ == "__main__":
    tee.run(__file__, __doc__, main)
