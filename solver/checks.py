"""The checks of a run's contact-force history: `check` gives its status and
message ('ok', 'unsettled', 'unstable', 'unresolved', 'diverged'), from the
settling of the force at the end of the run, its content next to f_max
(`resolution_level`) and the node-passing ring of the grid (docs/status.md). Pure
numerics on the histories: no solver stage is run here.
"""

from __future__ import annotations

import numpy as np

SETTLE_STRETCH = 0.1  # fraction of the run checked for settling
# Resolution check: the part of Q - Q0 in the top band of frequencies [RESOLVE_BAND
# f_max, f_max], as its largest size in the time domain over Q0. The force's content
# above f_max is cut off; where the band next to it stays below RESOLVE_TOL, the
# cut moved Q_max/Q0 and min Q/Q0 by at most 0.007 in the calibration study
# (benchmarks/status_study.py, docs/status.md). The grid's own floor (the wheel
# passing nodes at v / dx) reaches ~0.002 Q0 when v / dx is near f_max.
RESOLVE_BAND = 0.8
RESOLVE_TOL = 5e-3
# What 'ok' claims (docs/status.md): Q_max/Q0 and min Q/Q0 within ACCURACY_Q of the
# converged values (in units of Q0), the energy difference within ACCURACY_E of it
# (relative) or ACCURACY_E_ABS [J], whichever is larger.
ACCURACY_Q = 0.02
ACCURACY_E = 0.05
ACCURACY_E_ABS = 0.5
DIVERGE_Q = 1e3  # |Q| above this many Q0 is divergence
# Node passing: a wheel on the finite-difference beam is excited at v/dx (its load
# moves from node to node), which the march samples at 1/dt. A run that does not
# settle because more than NODE_SHARE of the deviation's energy at its end lies
# within NODE_BAND (relative) of that frequency is a grid effect: 'unresolved'.
# The check needs NODE_PERIODS periods of that line in the stretch, and applies to
# small deviations only (the node-passing ripple is O(h^2): 3e-4 Q0 at the paper's
# resolution, 5e-3 at the draft one in the hardest case seen, 1.2 c_ph,min).
NODE_BAND = 0.05
NODE_SHARE = 0.5
NODE_PERIODS = 12
NODE_MAX_DEV = 0.02
# A sprung vehicle's own modes (with the wheel held: the body's bounce at 1-3 Hz,
# the bogie's at ~10 Hz) ring for seconds after the transition, hundreds of
# metres: a free vibration of the vehicle, computed exactly, not a transient of
# the track. The settling checks then look at the contact force above
# SPRUNG_SPLIT times the highest of these frequencies (a zero-phase Butterworth
# high-pass of order SPRUNG_ORDER, padded over SPRUNG_PAD periods of its corner).
SPRUNG_SPLIT = 3.0
SPRUNG_ORDER = 4
SPRUNG_PAD = 3.0
# Statuses that are a verdict on the physics, not a doubt about the numbers: the
# results are as accurate as 'ok' claims ('unstable': the wheel's vibration grows
# or does not die out; it is computed faithfully).
PHYSICAL_STATUSES = ("ok", "unstable")


def trusted(status: str) -> bool:
    """True for a status whose numbers can be used (PHYSICAL_STATUSES)."""
    return str(status) in PHYSICAL_STATUSES


def node_passing_share(dev, dt, node_rate) -> tuple[float, float]:
    """(share, f_alias): the part of the energy of dev (Q/Q0 - 1 over a stretch)
    within NODE_BAND (or the window's resolution) of the wheel's node-passing
    frequency v/dx as the march samples it (folded into [0, 1/(2 dt)]), and that
    folded frequency [Hz]."""
    fs = 1.0 / dt
    f_alias = abs(node_rate - fs * np.round(node_rate / fs))
    d = np.asarray(dev, dtype=float)
    d = (d - d.mean()) * np.hanning(d.size)
    power = np.abs(np.fft.rfft(d)) ** 2
    f = np.fft.rfftfreq(d.size, dt)
    total = power[1:].sum()
    if total <= 0.0:
        return 0.0, float(f_alias)
    # the Hann window's main lobe is 2 bins either side of a line
    near = np.abs(f - f_alias) <= max(NODE_BAND * f_alias, 3.0 * f[1])
    return float(power[near].sum() / total), float(f_alias)


def settling_deviation(Q, Q0, dt, slow_hz=None) -> np.ndarray:
    """Q/Q0 - 1, the quantity the settling checks look at; for a sprung vehicle
    (slow_hz [Hz]: the highest natural frequency of its sprung masses) only its
    part above SPRUNG_SPLIT slow_hz (see SPRUNG_SPLIT)."""
    dev = np.asarray(Q, dtype=float) / Q0 - 1.0
    if not slow_hz:
        return dev
    # scipy.signal (with the scipy.stats it imports: ~50 MiB and ~0.5 s) is loaded
    # only when a sprung vehicle needs it, not by every process that imports solver
    from scipy import signal

    corner = min(SPRUNG_SPLIT * slow_hz, 0.25 / dt)
    sos = signal.butter(SPRUNG_ORDER, corner, "highpass", fs=1.0 / dt, output="sos")
    pad = min(int(SPRUNG_PAD / (corner * dt)), dev.size - 1)
    return signal.sosfiltfilt(sos, dev, padlen=pad)


def check(result_arrays, Q0, f_max, dt, settle_tol, node_rate=None, slow_hz=None):
    """(status, message) from the histories (node_rate = v/dx [1/s]; slow_hz
    [Hz]: see `settling_deviation`)."""
    Q = result_arrays["Q"]
    for name, arr in result_arrays.items():
        if not np.all(np.isfinite(arr)):
            return "diverged", f"non-finite values in {name}: the march diverged"
    if np.max(np.abs(Q)) > DIVERGE_Q * Q0:
        return "diverged", f"|Q| exceeds {DIVERGE_Q:g} Q0: the march diverged"
    n = len(Q)
    k = max(int(SETTLE_STRETCH * n), 4)
    signed = settling_deviation(Q, Q0, dt, slow_hz)
    dev = np.abs(signed)
    dev_end = np.max(dev[-k:])
    dev_prev = np.max(dev[-2 * k : -k])
    which = (
        f" above {SPRUNG_SPLIT:g} x the vehicle's highest sprung frequency "
        f"({slow_hz:.3g} Hz)"
        if slow_hz
        else ""
    )
    level = resolution_level(Q, Q0, f_max, dt)
    if dev_end > settle_tol:
        if node_rate is not None and dev_end <= NODE_MAX_DEV:
            share, f_alias = node_passing_share(signed[-k:], dt, node_rate)
            # only where the stretch resolves the line (NODE_PERIODS of it)
            if share > NODE_SHARE and k * dt * f_alias >= NODE_PERIODS:
                return "unresolved", (
                    f"the contact force keeps ringing (|Q/Q0 - 1| = {dev_end:.3g} "
                    f"over the last {SETTLE_STRETCH:.0%}) at the wheel's node-passing "
                    f"frequency v/dx = {node_rate:.4g} Hz as the time step samples it "
                    f"({f_alias:.4g} Hz): a grid effect, not physics; refine dx "
                    "(and f_max)"
                )
        if dev_end > 1.5 * dev_prev and dev_end > 0.05:
            return "unstable", (
                f"the contact force grows towards the end of the domain "
                f"(|Q/Q0 - 1|{which} = {dev_end:.3g} over the last "
                f"{SETTLE_STRETCH:.0%}): "
                "unstable or super-critical motion"
            )
        return "unsettled", (
            f"the contact force has not settled before x = L: |Q/Q0 - 1|{which} "
            f"= {dev_end:.3g} > settle_tol = {settle_tol:g} over the last "
            f"{SETTLE_STRETCH:.0%} of the run; increase `length`"
        )
    if level > RESOLVE_TOL:
        return "unresolved", (
            f"the contact force's content at {RESOLVE_BAND:.0%}-100 % of f_max "
            f"reaches {level:.2g} Q0 (> {RESOLVE_TOL:g} Q0): raise f_max"
        )
    return "ok", "the run completed and the contact force settled"


def resolution_level(Q, Q0, f_max, dt) -> float:
    """max |Q_band(t)| / Q0, Q_band the part of Q - Q0 between RESOLVE_BAND f_max
    and f_max (a sharp band-pass of the whole history, mirrored at its end: a
    history that ends elsewhere than it starts, such as a vehicle still
    swinging on its suspension, then has no jump where the transform wraps
    round, which would show as content at every frequency)."""
    q = np.asarray(Q, dtype=float) - Q0
    n = q.size
    q = np.concatenate([q, q[::-1]])
    spec = np.fft.rfft(q)
    f = np.fft.rfftfreq(q.size, dt)
    spec[f < RESOLVE_BAND * f_max] = 0.0
    return float(np.max(np.abs(np.fft.irfft(spec, q.size)[:n])) / Q0)
