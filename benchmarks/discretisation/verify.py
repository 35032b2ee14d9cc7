"""Check the closed-form discrete Green's functions of disc.py.

Three checks, all on g-hat scaled by EI as in the solver, at s = sigma + 2 pi i f for
f = 0 ... 8000 Hz:

* FD2 closed form against ``solver.closure.infinite_inverse`` / h, offsets 0..400 nodes;
* the continuum g_cont(0) against FD2 (h = 0.05 m) at 50 Hz (same sign and scaling);
* every scheme of ``disc.CASES`` against a long banded solve with damping ramps at the
  ends (offsets 0..20 m), and the banded solve against one with a larger domain and
  pads.

Errors are relative to the peak |g| over the offsets (dimensionless).

Run from the project root (about 11 s on the 2-core machine):

    OMP_NUM_THREADS=1 python3 benchmarks/discretisation/verify.py [--out DIR]
"""

import numpy as np

import disc
import tee

FREQS = [0, 250, 500, 1000, 2000, 4000, 6000, 8000]


def main(out_dir=None):
    s = disc.SIG + 2j * np.pi * np.array(FREQS, float)
    print(
        "FD2 closed form vs closure.infinite_inverse/h (offsets 0..400), "
        "max rel to peak"
    )
    for h in (0.05, 0.1):
        S = disc.Scalar("FD2", h, s)
        d = np.arange(401)
        a = S.g(d)
        b = disc.infinite_inverse(d, disc.lam_of(s), h) / h
        print(f"  h={h}: {np.max(np.abs(a - b)) / np.max(np.abs(b)):.2e}")
    # continuum sign convention vs FD: g_cont(0) and g_FD2(0) at 50 Hz
    s50 = disc.SIG + 2j * np.pi * 50
    print(
        "g_cont(0), g_FD2(0) at 50 Hz:",
        disc.g_cont([0.0], [s50])[0, 0],
        disc.Scalar("FD2", 0.05, [s50]).g(0)[0],
    )
    print()
    print(
        "closed form vs banded solve (n nodes, damping ramps), "
        "max over offsets 0..D rel to peak"
    )
    worst = 0
    for name, h in disc.CASES:
        errs = []
        ends = []
        for sf in s:
            D = int(round(20 / h))
            if name == "FE":
                ob = disc.banded_hermite(h, sf, n=8001, pad=1500, dout=D)
                ob2 = disc.banded_hermite(h, sf, n=12001, pad=3000, dout=D)
                cf = disc.Hermite(h, [sf]).g(np.arange(D + 1))[:, 0]
            else:
                ob = disc.banded_scalar(name, h, sf, n=16001, pad=3000, dout=D)
                ob2 = disc.banded_scalar(name, h, sf, n=24001, pad=6000, dout=D)
                cf = disc.Scalar(name, h, [sf]).g(np.arange(D + 1))[:, 0]
            pk = np.max(np.abs(cf))
            errs.append(np.max(np.abs(ob - cf)) / pk)
            ends.append(np.max(np.abs(ob - ob2)) / pk)
        worst = max(worst, max(errs))
        per_f = " ".join(f"{e:.0e}" for e in errs)
        print(
            f"  {name:4s} h={h}: closed-vs-banded max {max(errs):.1e} "
            f"(per f: {per_f}); "
            f"two domain/pad sizes differ {max(ends):.1e}"
        )
    print("worst", worst)


if __name__ == "__main__":
    tee.run(__file__, __doc__, main)
