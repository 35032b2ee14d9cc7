"""The run of a vehicle on several wheels (a bogie, a car) as a
`result.Result`: its wheels marched on their track response
(`wheels.wheels_run`), the leading wheel's histories where one wheel's are,
every further wheel's in `Result.wheels`, and the checks of `checks.check`
applied to each wheel.

The summary describes the vehicle: q_max_ratio and q_min_ratio are the extremes
over its wheels, contact_loss the stretches where any wheel is off the rail,
energy_difference the whole vehicle's (its wheels' power input less the
constant loads'), the status the worst wheel's; `wheels` lists each wheel's own
figures (docs/vehicles.md). Sign convention as everywhere: w, u positive upward,
Q >= 0 pushes the beam down. SI units.
"""

from __future__ import annotations

import time

import numpy as np

from .checks import ACCURACY_E, ACCURACY_E_ABS, check, resolution_level
from .energy import contact_loss_intervals, energy_difference, power_input
from .params import Numerics, RailGeometry, Vehicle
from .result import Result, rail_summary, run_header, sprung_report
from .suspension import natural_frequencies, suspension
from .wheels import WheelsResponse, wheels_run

# the statuses from the worst: the vehicle's is its worst wheel's
SEVERITY = ("diverged", "unstable", "unsettled", "unresolved", "ok")


def _merge(intervals) -> list:
    """The union of [[t0, t1], ...] stretches, sorted and merged."""
    out = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _vehicle_summary(susp, wr, freqs, P_const_end: float) -> tuple[dict, dict]:
    """({name: (y, a)} of the DOFs above the wheels, and the summary's
    'vehicle' entry, as `simulate._sprung_histories` gives them for one wheel:
    DOF names, natural frequencies with the wheels held [Hz] (freqs), the largest
    |acceleration| of each DOF [m/s^2 or rad/s^2], the energy the dashpots
    dissipated [J], and `energy_tail` [J], how much the energy difference may
    still change while the sprung masses ring after the run (their vibration
    energy E relative to the wheels bounds a primary's force swing by
    sqrt(2 E k_p) + c_p sqrt(2 E / m_frame); a relative swing delta changes the
    power input ~2 P_const delta, over the slowest mode's cycle)."""
    y, yd, dt = wr.y, wr.y_dot, wr.t[1] - wr.t[0]
    wheels = list(susp.contacts)
    lift = np.zeros(susp.n)  # the rigid translation: every height, no pitch
    for i, name in enumerate(susp.names):
        lift[i] = 0.0 if name.endswith("_pitch") else 1.0
    rel_y = y[-1:] - lift * y[-1, wheels].mean()
    rel_v = yd[-1:] - lift * yd[-1, wheels].mean()
    e_vib = float(susp.energy(rel_y, rel_v)[0])
    # the leading wheel's frame: the DOF its primary spring ties it to
    frame = next(
        j for j in range(susp.n) if j not in wheels and susp.stiff[wheels[0], j]
    )
    k_p = -susp.stiff[wheels[0], frame]
    c_p = -susp.damp[wheels[0], frame]
    m_b = susp.mass[frame, frame]
    Q0 = float(np.mean(wr.summary["Q0"]))
    delta = (np.sqrt(2 * e_vib * k_p) + c_p * np.sqrt(2 * e_vib / m_b)) / Q0
    tail = 2.0 * abs(P_const_end) * delta / (2.0 * np.pi * freqs[0])
    return sprung_report(susp, y, yd, wr.acc, dt, freqs, e_vib, tail)


def wheels_result(
    resp: WheelsResponse,
    vehicle: Vehicle,
    rail: RailGeometry | None = None,
    v_ratio: float | None = None,
):
    """The `result.Result` of `vehicle` (a bogie or a car: vehicle.n_wheels >
    1) on its computed track response `resp` (`wheels.wheels_response` for
    vehicle.offsets); rail: the rail top's geometry (None: straight)."""
    t0 = time.perf_counter()
    if tuple(vehicle.offsets) != tuple(resp.offsets):
        raise ValueError(
            f"the vehicle's wheels {vehicle.offsets!r} m are not the response's "
            f"{resp.offsets!r} m"
        )
    num: Numerics = resp.numerics
    susp = suspension(vehicle)
    Q0 = vehicle.Q0
    rail = None if rail is None or rail.straight else rail
    wr = wheels_run(resp, susp, Q0, vehicle.C_H, rail=rail)
    t_march = time.perf_counter() - t0
    dt = resp.dt
    freqs = natural_frequencies(susp)
    per_wheel, checks = [], []
    for i, d in enumerate(resp.offsets):
        u_dot = wr.y_dot[:, susp.contacts[i]]
        arrays = dict(
            Q=wr.Q[i],
            w=wr.w[i],
            u=wr.u[i],
            w_dot=wr.w_dot[i],
            u_dot=u_dot,
            P=power_input(wr.Q[i], wr.w_dot[i]),
            P_const=power_input(Q0, wr.w_dot_const[i]),
            w_const=wr.w_const[i],
        )
        status, message = check(
            arrays,
            Q0,
            num.f_max,
            dt,
            num.settle_tol,
            node_rate=resp.v / num.dx,
            slow_hz=float(max(freqs)),
        )
        checks.append((status, message))
        arrays.update(
            offset=float(d),
            w_dot_const=wr.w_dot_const[i],
            r=None if wr.r is None else wr.r[i],
        )
        per_wheel.append(arrays)
    P_const_end = sum(float(a["P_const"][-1]) for a in per_wheel)
    sprung, vehicle_summary = _vehicle_summary(susp, wr, freqs, P_const_end)
    worst = min(range(len(checks)), key=lambda i: SEVERITY.index(checks[i][0]))
    if checks[worst][0] == checks[0][0]:
        worst = 0  # the leading wheel's message when it is as bad as any
    status, message = checks[worst]
    if worst > 0:
        message = (
            f"wheel {worst + 1} ({resp.offsets[worst]:g} m behind the first): "
            + message
        )
    e_diffs = [energy_difference(a["P"], a["P_const"], dt) for a in per_wheel]
    e_diff = float(sum(e_diffs))
    tail = vehicle_summary["energy_tail"]
    if status == "ok" and tail > max(ACCURACY_E * abs(e_diff), ACCURACY_E_ABS):
        message += (
            f"; the sprung masses still vibrate at the end: the energy difference "
            f"may change by ~{tail:.3g} J ({tail / max(abs(e_diff), 1e-300):.0%}) "
            "until they settle (a longer `length` includes more of it)"
        )
    t = wr.t
    losses = [contact_loss_intervals(t, a["Q"]) for a in per_wheel]
    union = _merge([list(iv) for loss in losses for iv in loss])
    levels = [resolution_level(a["Q"], Q0, num.f_max, dt) for a in per_wheel]
    wheels_summary = [
        {
            "wheel": i + 1,
            "offset": a["offset"],
            "q_max_ratio": float(np.max(a["Q"]) / Q0),
            "q_min_ratio": float(np.min(a["Q"]) / Q0),
            "contact_loss": losses[i],
            "contact_loss_duration": float(sum(b - a_ for a_, b in losses[i])),
            "energy_difference": e_diffs[i],
            "resolution_level": levels[i],
            "status": checks[i][0],
            "message": checks[i][1],
        }
        for i, a in enumerate(per_wheel)
    ]
    meta = resp.meta
    lead = per_wheel[0]
    summary = {
        **run_header(
            resp, vehicle.v_ratio if v_ratio is None else v_ratio, meta["x_tc"]
        ),
        "Q0": Q0,
        "M": vehicle.M,
        "q_max_ratio": max(w["q_max_ratio"] for w in wheels_summary),
        "q_min_ratio": min(w["q_min_ratio"] for w in wheels_summary),
        "contact_loss": union,
        "contact_loss_duration": float(sum(b - a for a, b in union)),
        "energy_difference": e_diff,
        "vehicle": vehicle_summary,
        "wheels": wheels_summary,
        **({} if rail is None else {"rail": rail_summary(rail, wr.r[0])}),
        "status": status,
        "message": message,
        "resolution_level": float(max(levels)),
        "timing": {
            "green_s": meta["green_s"],
            "initial_s": meta["initial_s"],
            "march_s": t_march,
        },
    }
    return Result(
        t=t,
        x=wr.x,
        Q=lead["Q"],
        w=lead["w"],
        u=lead["u"],
        w_dot=lead["w_dot"],
        u_dot=lead["u_dot"],
        P=lead["P"],
        P_const=lead["P_const"],
        w_const=lead["w_const"],
        w_dot_const=lead["w_dot_const"],
        summary=summary,
        status=status,
        message=message,
        _response=resp,
        _vehicle=vehicle,
        sprung=sprung,
        r=lead["r"],
        _rail=rail,
        wheels=per_wheel[1:],
        _q_run_in=wr.q_run_in,
    )
