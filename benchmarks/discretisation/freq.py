"""Measurement 1: frequency-domain error of each discretisation, and its wavenumbers.

For every scheme of ``disc.CASES`` and f = 0 ... 8000 Hz (s = sigma + 2 pi i f):

* |g_disc - g_cont| / max_r |g_cont| at r = 0, 0.5, 1, 2, 5, 10, 20 m and the max over
  all nodes r <= 20 m (g-hat scaled by EI as in the solver; the error is
  dimensionless). For the FE, off-node distances (marked *) use its Hermite field;
* the continuum wavenumber kk [1/m], nodes per wavelength, the relative error of the
  discrete propagating and evanescent wavenumbers, and the largest |r| of the spurious
  roots of the wide stencils (FD4, FD6).

Run from the project root (about 2 s on the 2-core machine):

    OMP_NUM_THREADS=1 python3 benchmarks/discretisation/freq.py [--out DIR]
"""

import numpy as np

import disc
import tee

FREQS = np.array([0, 250, 500, 1000, 2000, 4000, 6000, 8000], float)
R = np.array([0, 0.5, 1, 2, 5, 10, 20.0])


def row(cells):
    """A markdown table row."""
    return "| " + " | ".join(cells) + " |"


def main(out_dir=None):
    s = disc.SIG + 2j * np.pi * FREQS
    rr = np.linspace(0, 20, 4001)
    gc_all = disc.g_cont(rr, s)
    peak = np.abs(gc_all).max(0)  # max_r |g_cont| per f
    print(
        "relative error |g_disc - g_cont| / max_r|g_cont|; rows r [m], cols f [Hz]; "
        "'all' = max over nodes r<=20 m"
    )
    summary = {}
    for name, h in disc.CASES:
        S = disc.make(name, h, s)
        print(f"\n### {name} h={h}")
        print(row(["r [m]", *(f"{int(f)}" for f in FREQS)]))
        print("|---|" + "---|" * len(FREQS))
        for r in R:
            d = r / h
            if name == "FE" and abs(d - round(d)) > 1e-9:
                gd = S.g_at(np.array([d]))[0]
                tag = "*"
            else:
                gd = S.g(np.array([round(d)]))[0]
                tag = ""
            e = np.abs(gd - disc.g_cont([r], s)[0]) / peak
            print(row([f"{r:g}{tag}", *(f"{x:.1e}" for x in e)]))
        dn = np.arange(int(round(20 / h)) + 1)
        e = np.abs(S.g(dn) - disc.g_cont(dn * h, s)).max(0) / peak
        summary[(name, h)] = e
        print(row(["all", *(f"{x:.1e}" for x in e)]))
    print("\n## summary: max over nodes r<=20 m, rel. to max|g_cont|")
    print(row(["scheme", "h", *(f"{int(f)} Hz" for f in FREQS)]))
    print("|---|---|" + "---|" * len(FREQS))
    for (name, h), e in summary.items():
        print(row([name, f"{h}", *(f"{x:.1e}" for x in e)]))

    print(
        "\n## propagating wavenumber: kk (continuum, e^{-i kk r}), "
        "nodes per wavelength 2 pi/(Re kk h), rel error |kd - kk|/|kk|"
    )
    kk = disc.wavenumber(s, disc.RHO, disc.C, disc.K)
    print(row(["f [Hz]", *(f"{int(f)}" for f in FREQS)]))
    print("|---|" + "---|" * len(FREQS))
    print(row(["Re kk [1/m]", *(f"{x.real:.2f}" for x in kk)]))
    print(row(["Im kk [1/m]", *(f"{x.imag:.3f}" for x in kk)]))
    for h in (0.05, 0.1, 0.2):
        nodes = (f"{2 * np.pi / (x.real * h):.1f}" for x in kk)
        print(row([f"nodes/wavelength h={h}", *nodes]))
    for name, h in disc.CASES:
        S = disc.make(name, h, s)
        kp, ke, kk = S.modes()
        rel_p = np.abs(kp - kk) / np.abs(kk)
        rel_e = np.abs(ke - kk) / np.abs(kk)
        print(row([f"{name} h={h}: prop.", *(f"{x:.1e}" for x in rel_p)]))
        print(row([f"{name} h={h}: evan.", *(f"{x:.1e}" for x in rel_e)]))
        if getattr(S, "P", 2) > 2:
            others = []
            for f in range(len(FREQS)):
                phys = {S.i_phys[0][f], S.i_phys[1][f]}
                sp = [r for i, r in enumerate(S.roots[f]) if i not in phys]
                others.append(max(abs(r) for r in sp))
            label = f"{name} h={h}: max abs spurious root"
            print(row([label, *(f"{x:.3f}" for x in others)]))


if __name__ == "__main__":
    tee.run(__file__, __doc__, main)
