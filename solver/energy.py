"""Power and energy input (Eqs. 40-41 with errata item 15).

Power input is the rate of work done by the wheel (or by the constant load) on the
beam. With w positive upward and the load pushing down, P_in = -Q dw/dt at x = v t,
where dw/dt is the partial time derivative at fixed x. It is positive in the steady
state, where it equals the power dissipated by the foundation's dashpots.
SI units: W, J, N, m/s.
"""

from __future__ import annotations

import numpy as np


def power_input(Q, w_dot):
    """P_in = -Q w_dot [W] (Q [N] pushes down, w_dot [m/s] upward positive)."""
    return -np.asarray(Q) * np.asarray(w_dot)


def energy_difference(P_osc, P_const, dt) -> float:
    """Integral of P_osc - P_const over the run [J] (trapezoid rule)."""
    return float(np.trapezoid(np.asarray(P_osc) - np.asarray(P_const), dx=dt))


def spectrum(signal, dt, pad: int = 4):
    """Amplitude |int s(t) e^{-i omega t} dt| of a sampled signal (Eq. 41).

    Returns (f [Hz], amplitude [unit * s]); zero-padded to `pad` times the next power
    of two for a smooth curve.
    """
    x = np.asarray(signal, dtype=float)
    n = 1 << int(np.ceil(np.log2(max(len(x), 2))))
    n *= pad
    amp = np.abs(np.fft.rfft(x, n=n)) * dt
    f = np.fft.rfftfreq(n, d=dt)
    return f, amp


def dissipated_power(c_nodes, w_dot_nodes, h):
    """Power dissipated by the dashpots, int c (dw/dt)^2 dx [W], trapezoid on nodes.

    c_nodes [N s/m^2] (unscaled), w_dot_nodes [m/s] on a uniform grid of step h [m].
    """
    return float(np.trapezoid(np.asarray(c_nodes) * np.asarray(w_dot_nodes) ** 2, dx=h))


def contact_loss_intervals(t, Q):
    """[[t_start, t_end], ...] [s] of the stretches where Q == 0 (wheel off the rail).

    t_start is the first sample with Q = 0 and t_end the first later sample with
    Q > 0 (or the last sample if contact is not regained).
    """
    off = np.asarray(Q) <= 0.0
    if not off.any():
        return []
    edges = np.diff(off.astype(int))
    starts = list(np.nonzero(edges == 1)[0] + 1)
    ends = list(np.nonzero(edges == -1)[0] + 1)
    if off[0]:
        starts.insert(0, 0)
    if off[-1]:
        ends.append(len(off) - 1)
    return [[float(t[a]), float(t[b])] for a, b in zip(starts, ends, strict=True)]
