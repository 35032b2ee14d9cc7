"""One run of the model: `simulate(track, transition, vehicle, numerics)`.

The driver places the domain (x_tc, L), builds the operator, the Green's function
along the path and the initial-condition response, marches the contact force for the
oscillator and evaluates the moving constant load from the same Green's function,
then checks the result (NaN, divergence, settling, resolution) and reports it in
`Result.status` and `Result.message`.

Sign convention: w (beam) and u (wheel) positive upward; Q >= 0 pushes the beam down.
Power input P = -Q dw/dt (rate of work done on the beam, positive in steady state).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .contact import convolve, convolve_rows, march, march_sprung
from .dispersion import c_ph_min, eigenfield
from .foundation import make_foundation
from .energy import (
    contact_loss_intervals,
    energy_difference,
    power_input,
)
from .params import (
    Numerics,
    ParameterError,
    RailGeometry,
    Track,
    Transition,
    Vehicle,
)
from .bogie import wheels_result
from .checks import (  # noqa: F401  (the checks' names, as they were here)
    ACCURACY_E,
    ACCURACY_E_ABS,
    ACCURACY_Q,
    DIVERGE_Q,
    NODE_BAND,
    NODE_MAX_DEV,
    NODE_PERIODS,
    NODE_SHARE,
    PHYSICAL_STATUSES,
    RESOLVE_BAND,
    RESOLVE_TOL,
    SETTLE_STRETCH,
    SPRUNG_ORDER,
    SPRUNG_PAD,
    SPRUNG_SPLIT,
    check,
    node_passing_share,
    resolution_level,
    settling_deviation,
    trusted,
)
from .green import reuse_tables
from .response import TrackResponse, boundary_margin, track_response
from .result import (  # noqa: F401  (SOLVER_VERSION, as it was here)
    SOLVER_VERSION,
    Domain,
    Result,
    rail_summary,
    run_header,
    sprung_report,
)
from .suspension import natural_frequencies, suspension
from .wheels import wheels_response

_check = check  # the name the tests and studies know


# Automatic length: the first computational length behind the transition, and its
# growth when the contact force has not settled.
TAIL_MIN = 10.0  # m behind the transition for the first try, at least
TAIL_TIME = 0.2  # s: ... or the distance run in this time (the reference wheel's
# bounce, ~56 Hz with ~12 % damping on the stiff side of Fig. 6, decays in it)
TAIL_MAX_GROWTH = 3.0  # at most this factor per extension
MAX_EXTENSIONS = 3
# The wheel the automatic length is made for: the heaviest of the dashboard's range
# with Table 1's dead load and Hertz constant (heavier wheels settle more slowly).
REFERENCE_WHEEL = Vehicle(M=2000.0)
TAIL_MAX = 150.0  # m: the automatic length never extends further behind the transition
UNSTABLE_FACTOR = 3.0  # a non-decaying |Q/Q0 - 1| above this many settle_tol (the
# numerical floor behind a transition is below 1e-3 at the dashboard resolution)


def soft_stiffness(track: Track, transition: Transition) -> float:
    """Foundation stiffness [N/m^2] of the soft domain (reference for v_ratio)."""
    if transition.profile is not None:
        ks = transition.profile[1]
        return float(min(ks[0], ks[-1]))
    return track.k_soft


def speed(track: Track, transition: Transition, vehicle: Vehicle) -> float:
    """v [m/s] = v_ratio * c_ph,min of the soft domain."""
    return vehicle.v_ratio * c_ph_min(
        track.EI, track.rho, soft_stiffness(track, transition)
    )


def _side_stiffness(track, transition):
    """(k_left, k_right, c_left) [N/m^2, N s/m^2]: the foundation before the
    first change of stiffness and after the last (a structure's far side is
    its near side), and the left side's damping."""
    found = make_foundation(
        track, transition, 0.0 if transition.x_tc is None else transition.x_tc
    )
    return found.k_left, found.k_right, found.c_left


def eigenfield_length(track, k_left, v, Q0, tol, c_left=None) -> float:
    """Distance ahead of the load [m] where the eigenfield (and its velocity) fall
    below tol times their values at the load (c_left [N s/m^2] the left side's
    damping, default Track.damping(k_left))."""
    EI = track.EI
    c_left = track.damping(k_left) if c_left is None else c_left
    ef = eigenfield(v, track.rho / EI, c_left / EI, k_left / EI, Q0 / EI)
    decay = -ef.k[[0, 3]].imag  # ahead: k1, k4 have Im < 0
    amp = np.abs(ef.amp[[0, 3]])
    ref = abs(ef.w(0.0))
    dist = 0.0
    for weight in (np.ones(2), np.abs(ef.k[[0, 3]]) * v):
        ref_w = ref if weight[0] == 1 else max(abs(ef.w_dot(0.0)), 1e-300)
        # the slowest decaying term dominates far ahead
        z = np.log(np.maximum(weight * amp, 1e-300) * 2 / (tol * ref_w)) / decay
        dist = max(dist, float(np.max(z)))
    return dist


def simulate(
    track: Track | None = None,
    transition: Transition | None = None,
    vehicle: Vehicle | None = None,
    numerics: Numerics | None = None,
    *,
    progress=None,
    provider=None,
    stream=None,
    domain: Domain | None = None,
    rail: RailGeometry | None = None,
    wheels_provider=None,
) -> Result:
    """Run the case and return a Result (never raises for a physical failure: the
    status says 'ok', 'unsettled', 'unstable', 'unresolved' or 'diverged').

    With an automatic length (numerics.length None) the domain is first decided
    for the reference wheel; `domain` (the `Result.domain` of an earlier run of
    the same track, transition, speed and numerics) hands that decision over and
    skips those runs. It is ignored when the length is given.

    progress(stage, fraction) is called during the long stages ('green', 'initial',
    'march'). stream(n0, cols) receives the time histories while the march runs
    (see `vehicle_run`; an automatic length extension re-runs it from n0 = 0).
    provider(track, transition, v_ratio, numerics, x_tc, length, v,
    progress) -> TrackResponse replaces the computation of the vehicle-independent
    stage (the cached service passes one). Invalid parameters raise ParameterError
    when the objects are built.

    rail: the rail top's geometry (`RailGeometry`; None or a straight one: the
    paper's straight rail). It changes only the march, except where it extends
    beyond the track's own domain: an automatic x_tc moves so that it starts at
    or after x = 0 (a given one must leave room for it), and the run continues
    behind its end as behind the transition's (`rail_placement`).

    A bogie or a car (vehicle.n_wheels > 1) runs on the track response of its
    wheels' paths (`wheels.wheels_response`; wheels_provider(track, transition,
    v_ratio, numerics, x_tc, length, v, offsets, progress) -> WheelsResponse
    replaces its computation), in the domain the reference wheel decides,
    lengthened by the last wheel's offset so that it runs as far behind
    the transition (it is not extended further: its wheels' statuses say
    whether they settled). `stream` then receives the whole history at once.
    """
    track = Track() if track is None else track
    transition = Transition() if transition is None else transition
    vehicle = Vehicle() if vehicle is None else vehicle
    numerics = Numerics() if numerics is None else numerics
    for obj, cls in (
        (track, Track),
        (transition, Transition),
        (vehicle, Vehicle),
        (numerics, Numerics),
        (RailGeometry() if rail is None else rail, RailGeometry),
    ):
        if not isinstance(obj, cls):
            raise ParameterError(f"expected a {cls.__name__}, got {type(obj).__name__}")
    t_start = time.perf_counter()
    v = speed(track, transition, vehicle)
    k_left, k_right, c_left = _side_stiffness(track, transition)
    auto_x = transition.x_tc is None
    x_tc = transition.x_tc
    if auto_x:
        # the first change of stiffness starts where the eigenfield has decayed
        x_start = eigenfield_length(
            track, k_left, v, 1.0, numerics.eigenfield_tol, c_left
        )
        x_tc = x_start + (transition.lt / 2 if transition.profile is None else 0.0)
    x_end = make_foundation(track, transition, x_tc).extent[1]  # the last change
    rail = None if rail is None or rail.straight else rail
    x_tc, x_end = rail_placement(rail, x_tc, x_end, auto_x)
    auto_l = numerics.length is None
    margin = boundary_margin(track, k_right)
    first_tail = max(TAIL_MIN, v * TAIL_TIME) + margin
    length = numerics.length if not auto_l else x_end + first_tail
    if length <= x_end + margin:
        raise ParameterError(
            f"`length` = {length:g} m must exceed the end of the transition "
            f"{'or of the rail geometry ' if rail else ''}"
            f"({x_end:g} m) by more than {margin:.3g} m (the run stops that far "
            "before L, where the boundary's closure error has decayed).",
            "length",
        )
    provider = compute_response if provider is None else provider
    extensions = 0
    # The automatic length is made for the reference wheels (the slowest to settle
    # of the dashboard's range), so that it depends on the track, the transition,
    # the speed and the numerics only: every wheel in that range then shares one
    # track response. Only a wheel that settles more slowly still extends it.
    decided = None
    wheels = [vehicle]
    if auto_l and domain is not None:
        if not isinstance(domain, Domain):
            raise TypeError(f"domain must be a Domain, got {type(domain).__name__}")
        length, extensions = domain.length, domain.extensions
        decided = domain
    elif auto_l:
        wheels.insert(0, replace(REFERENCE_WHEEL, v_ratio=vehicle.v_ratio))
    resp, resp_length = None, None
    # an extended domain reuses the Green's function's lag tables (green.py)
    with reuse_tables():
        for wheel in wheels:
            final = wheel is vehicle
            if final and auto_l and decided is None:
                decided = Domain(length=length, extensions=extensions)
            tries = 0
            while True:
                if final and vehicle.n_wheels > 1:
                    res = _bogie(
                        track,
                        transition,
                        vehicle,
                        numerics,
                        x_tc,
                        length,
                        v,
                        auto_l,
                        progress,
                        stream,
                        rail,
                        wheels_provider,
                    )
                    break
                if resp_length != length:  # the same domain: the same response
                    resp = provider(
                        track,
                        transition,
                        vehicle.v_ratio,
                        numerics,
                        x_tc,
                        length,
                        v,
                        progress,
                    )
                    resp_length = length
                if final:
                    res = vehicle_run(resp, wheel, progress, stream, rail=rail)
                else:
                    res = vehicle_run(resp, wheel)
                tries += 1
                again = res.status == "unsettled" and tries <= MAX_EXTENSIONS
                if not (auto_l and again):
                    break
                growth = _tail_growth(res, x_end, numerics)
                tail = length - x_end
                if growth is None:
                    if final:
                        _no_decay(res, numerics)
                    break
                if tail >= TAIL_MAX:
                    if final:
                        res.message += (
                            f"; the automatic length stops {TAIL_MAX:g} m behind "
                            "the end"
                        )
                        res.summary["message"] = res.message
                    break
                length = x_end + min(tail * growth, TAIL_MAX)
                extensions += 1
    res.summary["elapsed_s"] = time.perf_counter() - t_start
    res.summary["length_extensions"] = extensions
    res.summary["x_tc_auto"] = auto_x
    res.summary["length_auto"] = auto_l
    res.domain = decided
    return res


def compute_wheels_response(
    track, transition, v_ratio, numerics, x_tc, length, v, offsets, progress=None
):
    """Default provider of the vehicle-independent stage of several wheels (no
    caching)."""
    return wheels_response(
        track, transition, numerics, x_tc, length, v, offsets, progress
    )


def _bogie(
    track,
    transition,
    vehicle,
    numerics,
    x_tc,
    length,
    v,
    auto_l,
    progress,
    stream,
    rail,
    provider,
) -> Result:
    """The run of a bogie or a car in the decided domain (see `simulate`)."""
    if auto_l:  # the last wheel runs as far behind the transition as one does
        length = length + max(vehicle.offsets)
    provider = compute_wheels_response if provider is None else provider
    resp = provider(
        track,
        transition,
        vehicle.v_ratio,
        numerics,
        x_tc,
        length,
        v,
        vehicle.offsets,
        progress,
    )
    res = wheels_result(resp, vehicle, rail=rail)
    if progress is not None:
        progress("march", 1.0)
    if stream is not None:
        stream(0, {k: getattr(res, k) for k in HISTORY})
    return res


def rail_extent(rail: RailGeometry | None, x_tc: float):
    """(x0, x1, field) [m]: where the rail geometry is not constant, in the
    run's coordinates, and the field that places its start; None if straight."""
    if rail is None or rail.straight:
        return None
    s0, s1 = rail.extent()
    dip = rail.dip_depth != 0
    by_dip = dip and (
        rail.rail_profile is None or rail.dip_at - rail.dip_length / 2 <= s0
    )
    return x_tc + s0, x_tc + s1, "dip_at" if by_dip else "rail_profile"


def rail_placement(rail, x_tc: float, x_end: float, auto_x: bool):
    """(x_tc, x_last) [m] of a track with a rail geometry: the geometry must start
    at or after x = 0, where the run starts from the steady state on a straight
    rail (an automatic x_tc moves up so that it does; a given one raises
    ParameterError naming the geometry's field), and the run continues behind
    x_last, the end of the transition or of the geometry, whichever is later."""
    ext = rail_extent(rail, x_tc)
    if ext is None:
        return x_tc, x_end
    x0, x1, name = ext
    if x0 < 0.0:
        if not auto_x:
            raise ParameterError(
                f"the rail geometry starts at x = {x0:g} m, before the start of the "
                f"run (x = 0, {x_tc:g} m before the transition centre): move "
                f"`{name}` by at least {-x0:g} m towards the transition, or let "
                "`x_tc` be placed automatically to make room for it.",
                name,
            )
        x_end, x1, x_tc = x_end - x0, x1 - x0, x_tc - x0
    return x_tc, max(x_end, x1)


def _no_decay(res: Result, numerics: Numerics) -> None:
    """The deviation behind the transition does not decay: a sustained vibration
    well above the tolerance is reported as unstable, a plateau near it as a floor."""
    d = _settling(res)
    dev = float(np.max(np.abs(d[-max(len(d) // 10, 4) :])))
    if dev > UNSTABLE_FACTOR * numerics.settle_tol:
        res.status = "unstable"
        res.message = (
            f"the wheel's vibration does not decay behind the transition (|Q/Q0 - 1| "
            f"= {dev:.3g} at the end of the domain): unstable or super-critical motion"
        )
    else:
        res.message += (
            "; it does not decay further (a numerical floor: refine dx, f_max)"
        )
    res.summary.update(status=res.status, message=res.message)


def slow_frequency(summary: dict) -> float | None:
    """The highest natural frequency [Hz] of a run's sprung masses (None: one mass)."""
    freqs = summary.get("vehicle", {}).get("natural_frequencies") or []
    return max(freqs) if freqs else None


def _settling(res: Result) -> np.ndarray:
    s = res.summary
    return settling_deviation(res.Q, s["Q0"], s["dt"], slow_frequency(s))


def _tail_growth(res: Result, x_end: float, numerics: Numerics) -> float | None:
    """Factor for the stretch behind the transition, from the observed decay.

    The envelope of |Q/Q0 - 1| behind the transition decays about exponentially;
    a log-linear fit of its maxima over 1 m windows in the second half of that
    stretch gives the decay length, hence the extra length needed to reach half
    the settle tolerance (at least x1.3, at most TAIL_MAX_GROWTH). None when the
    envelope does not decay: a longer domain would not help.
    """
    dev = np.abs(_settling(res))
    x = res.x
    tail = x[-1] - x_end
    lo = x_end + 0.5 * tail
    edges = np.arange(lo, x[-1] + 1e-9, 1.0)
    if edges.size < 3:
        return TAIL_MAX_GROWTH
    centres, peaks = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (x >= a) & (x < b)
        if sel.any():
            centres.append(0.5 * (a + b))
            peaks.append(max(dev[sel].max(), 1e-12))
    slope = np.polyfit(centres, np.log(peaks), 1)[0]
    if slope >= 0:
        return None
    extra = np.log(peaks[-1] / (0.5 * numerics.settle_tol)) / -slope
    return float(np.clip((tail + extra) / tail, 1.3, TAIL_MAX_GROWTH))


def compute_response(
    track, transition, v_ratio, numerics, x_tc, length, v, progress=None
) -> TrackResponse:
    """Default provider of the vehicle-independent stage (no caching)."""
    return track_response(
        track, transition, v_ratio, numerics, x_tc, length, v, progress
    )


# the time histories of a Result (and of a `stream` block), in this order
HISTORY = (
    "t",
    "x",
    "Q",
    "w",
    "u",
    "w_dot",
    "u_dot",
    "P",
    "P_const",
    "w_const",
    "w_dot_const",
)
STREAM_CHUNKS = 25  # blocks of the march handed to a `stream` callback
STREAM_MIN_STEPS = 8


def vehicle_run(
    resp: TrackResponse,
    vehicle: Vehicle,
    progress=None,
    stream=None,
    rail: RailGeometry | None = None,
) -> Result:
    """The march for one wheel on a computed track response (cheap).

    rail: the rail top's geometry (None or straight: the straight rail, the
    results bit for bit as without it); its s is measured from resp.x_tc.

    stream(n0, cols), if given, receives the time histories block by block while
    the march runs: cols maps the HISTORY names (t, x, Q, w, u, w_dot, u_dot,
    P, P_const, w_const, w_dot_const; SI units, signs as in Result) to 1-D arrays of
    the steps n0 .. n0 + len - 1, in order; n0 = 0 starts a new run.
    progress("march", fraction), if given, is called after each block.
    """
    t0 = time.perf_counter()
    Q0, M_w, C_H = vehicle.Q0, vehicle.M, vehicle.C_H
    dt, N0 = resp.dt, resp.n0
    # the march runs from the start of the run-in; the histories are reported from
    # step N0 on, where x = 0 and t = 0 (see solver.response.RUN_IN)
    t = resp.t[N0:] - resp.t[N0]
    x = resp.v * t
    C, Ct = resp.C, resp.Ct
    w_ic, w_ic_t = Q0 * resp.w_ic1, Q0 * resp.w_ic1_t
    c1, ct1 = resp.unit_constant_load()
    w_c = (w_ic - Q0 * c1)[N0:]
    w_dot_c = (w_ic_t - Q0 * ct1)[N0:]
    u0 = -((Q0 / C_H) ** (2.0 / 3.0)) + Q0 * resp.we1
    rail = None if rail is None or rail.straight else rail
    r_all = None
    if rail is not None:
        # the wheel's position at every step of the march, the run-in included
        r_all = rail.r(resp.v * (resp.t - resp.t[N0]) - resp.x_tc)
        u0 += float(r_all[0])  # the static state on the rail where it starts
    P_c = power_input(Q0, w_dot_c)
    on_chunk = None
    if stream is not None or progress is not None:
        const = dict(t=t, x=x, P_const=P_c, w_const=w_c, w_dot_const=w_dot_c)

        def on_chunk(n0, n1, st):
            if progress is not None:
                progress("march", n1 / (resp.n_steps + 1))
            if stream is None or n1 <= N0:
                return
            n0 = max(n0, N0)
            wd = w_ic_t[n0:n1] - convolve_rows(Ct, st.Q, n0, n1)
            r0, r1 = n0 - N0, n1 - N0  # the reported steps
            cols = {k: v[r0:r1].copy() for k, v in const.items()}
            cols.update(
                Q=st.Q[n0:n1].copy(),
                w=st.w[n0:n1].copy(),
                u=st.u[n0:n1].copy(),
                u_dot=st.u_dot[n0:n1].copy(),
                w_dot=wd,
                P=power_input(st.Q[n0:n1], wd),
            )
            stream(r0, cols)

    chunk = max((resp.n_steps + 1) // STREAM_CHUNKS + 1, STREAM_MIN_STEPS)
    susp = suspension(vehicle) if vehicle.sprung else None
    if susp is None:
        mr = march(
            C, w_ic, dt, M_w, Q0, C_H, u0, chunk=chunk, on_chunk=on_chunk, r=r_all
        )
    else:
        mr = march_sprung(
            C, w_ic, dt, susp, Q0, C_H, u0, chunk=chunk, on_chunk=on_chunk, r=r_all
        )
    w_dot = (w_ic_t - convolve(Ct, mr.Q))[N0:]
    t_march = time.perf_counter() - t0
    if progress is not None:
        progress("march", 1.0)
    Q, w, u, u_dot = (a[N0:] for a in (mr.Q, mr.w, mr.u, mr.u_dot))
    P = power_input(Q, w_dot)
    arrays = dict(
        Q=Q,
        w=w,
        u=u,
        w_dot=w_dot,
        u_dot=u_dot,
        P=P,
        P_const=P_c,
        w_const=w_c,
    )
    num = resp.numerics
    sprung, vehicle_summary = {}, {"dofs": ["wheel"], "natural_frequencies": []}
    if susp is not None:
        sprung, vehicle_summary = _sprung_histories(susp, mr, Q, Q0, N0, dt, P_c)
    status, message = check(
        arrays,
        Q0,
        num.f_max,
        dt,
        num.settle_tol,
        node_rate=resp.v / num.dx,
        slow_hz=slow_frequency({"vehicle": vehicle_summary}),
    )
    loss = contact_loss_intervals(t, Q)
    e_diff = energy_difference(P, P_c, dt)
    tail = vehicle_summary.get("energy_tail", 0.0)
    if status == "ok" and tail > max(ACCURACY_E * abs(e_diff), ACCURACY_E_ABS):
        message += (
            f"; the sprung masses still vibrate at the end: the energy difference "
            f"may change by ~{tail:.3g} J ({tail / max(abs(e_diff), 1e-300):.0%}) "
            "until they settle (a longer `length` includes more of it)"
        )
    meta = resp.meta
    summary = {
        **run_header(resp, resp.v_ratio, resp.x_tc),
        "Q0": Q0,
        "M": M_w,
        "q_max_ratio": float(np.max(Q) / Q0),
        "q_min_ratio": float(np.min(Q) / Q0),
        "contact_loss": loss,
        "contact_loss_duration": float(sum(b - a for a, b in loss)),
        "energy_difference": e_diff,
        "vehicle": vehicle_summary,
        **({} if rail is None else {"rail": rail_summary(rail, r_all[N0:])}),
        "status": status,
        "message": message,
        "resolution_level": resolution_level(Q, Q0, num.f_max, dt),
        "timing": {
            "green_s": meta["green_s"],
            "initial_s": meta["initial_s"],
            "march_s": t_march,
        },
    }
    return Result(
        t=t,
        x=x,
        Q=Q,
        w=w,
        u=u,
        w_dot=w_dot,
        u_dot=u_dot,
        P=P,
        P_const=P_c,
        w_const=w_c,
        w_dot_const=w_dot_c,
        summary=summary,
        status=status,
        message=message,
        _response=resp,
        _vehicle=vehicle,
        _q_run_in=mr.Q[:N0].copy(),
        sprung=sprung,
        r=None if rail is None else r_all[N0:],
        _rail=rail,
    )


def _sprung_histories(susp, mr, Q, Q0, N0, dt, P_const):
    """({name: (y, a)} of the DOFs above the wheel over the reported steps, and
    the summary's 'vehicle' entry: DOF names, natural frequencies with the wheel
    held [Hz], the largest |acceleration| of each DOF [m/s^2], the energy the
    dashpots dissipated over the run [J], and `energy_tail` [J]: an estimate of
    how much the energy difference may still change while the sprung masses'
    remaining vibration dies out (their vibration energy relative to the wheel
    E bounds the primary's force on the wheel by sqrt(2 E k_p) + c_p
    sqrt(2 E / m_bogie); a relative force swing delta changes the power input by
    ~2 P_const delta, which integrates to ~2 P_const delta / omega over the
    slowest mode's cycle, omega = 2 pi f_min)."""
    n = susp.n
    X = mr.states[N0:]
    y, yd = X[:, :n], X[:, n:]
    rel_y, rel_v = y[-1:] - y[-1:, :1], yd[-1:] - yd[-1:, :1]
    e_vib = float(susp.energy(rel_y, rel_v)[0])
    k_p, c_p = -susp.stiff[0, 1], -susp.damp[0, 1]
    m_b = susp.mass[1, 1]
    delta = (np.sqrt(2 * e_vib * k_p) + c_p * np.sqrt(2 * e_vib / m_b)) / Q0
    freqs = natural_frequencies(susp)
    tail = 2.0 * abs(float(P_const[-1])) * delta / (2.0 * np.pi * freqs[0])
    force = np.zeros_like(y)
    force[:, 0] = Q - Q0
    acc = (force - y @ susp.stiff.T - yd @ susp.damp.T) / np.diag(susp.mass)
    return sprung_report(susp, y, yd, acc, dt, freqs, e_vib, tail)


def with_mass(result: Result, M: float) -> Result:
    """Re-run only the march for another wheel mass M [kg] on the same track
    (and the same rail geometry); a bogie's wheels all take M."""
    if result.wheels:
        return wheels_result(
            result.stage(), replace(result._vehicle, M=M), rail=result._rail
        )
    return vehicle_run(
        result.track_response(), replace(result._vehicle, M=M), rail=result._rail
    )


__all__ = [
    "Domain",
    "Result",
    "simulate",
    "speed",
    "trusted",
    "vehicle_run",
    "with_mass",
]
