"""A run's result: `Result` (the time histories at the contact and the summary),
the summary's shared entries (`run_header`, `rail_summary`, `sprung_report`) and
the solver's version, which keys the cache.

Sign convention: w (beam) and u (wheel) positive upward; Q >= 0 pushes the beam
down. Power input P = -Q dw/dt. SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .energy import spectrum
from .params import RailGeometry, Vehicle
from .response import TrackResponse

# 0.3.2: + sprung vehicles, the summary's "vehicle" entry; 0.3.3: a user's
# stiffness profile is placed at x_tc (it was at its own x), the track shapes and
# the rail geometry (the summary's "rail" entry). The paper's transition on a
# straight rail gives the same results bit for bit as 0.3.2, but a new version
# never reads a cache entry of an old one (a profile's entry would be wrong).
# 0.3.4: + a bogie and a car (`Vehicle.wheelbase`, `bogie_distance`, the
# summary's "wheels"); the resolution level reads the history mirrored at its
# end (a sprung vehicle's status may change; the histories are bit for bit
# 0.3.3's). 0.3.5: a bogie's or a car's stored track response keeps its grid
# (for the field w(x, t) under all its wheels); the results are 0.3.4's bit for
# bit. 0.4.0: the lag taper (`Numerics.lag_taper`, default 50 cycles): the
# Green's function along the path keeps the high frequencies at short lags only
# (Fig. 6 at the paper's resolution moves by 9e-6 Q0, the band of A^-1 is
# computed on 40 % of its rows). 0.5.0: the Green's function's frequency grid is
# stretched to the taper (`inversion.FrequencyGrid.stretch`: each frequency's
# step made for the lags that keep it; Fig. 6: 1040 -> 395 frequencies, the
# contact force within 1.3e-6 Q0 of 0.4.0's).
SOLVER_VERSION = "0.5.0"


@dataclass(frozen=True)
class Domain:
    """The automatic length decided for a track, transition, speed and numerics.

    length [m] behind which the reference wheel (`simulate.REFERENCE_WHEEL` at
    the case's speed) has settled, after `extensions` extensions of the first
    try. It does not depend on the wheel being run, so a caller may keep it and
    hand it to
    `simulate(domain=...)` for every other wheel on the same track: the
    reference wheel's runs are then skipped.
    """

    length: float
    extensions: int


@dataclass
class Result:
    """Time histories at the contact point and the run's summary.

    Arrays (length n_steps + 1, SI): t [s], x = v t [m], Q [N], w, u [m],
    w_dot, u_dot [m/s] (w_dot: partial time derivative at fixed x), P, P_const [W],
    w_const, w_dot_const (the moving constant load Q0 on the same track).
    """

    t: np.ndarray
    x: np.ndarray
    Q: np.ndarray
    w: np.ndarray
    u: np.ndarray
    w_dot: np.ndarray
    u_dot: np.ndarray
    P: np.ndarray
    P_const: np.ndarray
    w_const: np.ndarray
    w_dot_const: np.ndarray
    summary: dict
    status: str
    message: str
    _response: TrackResponse | None = field(default=None, repr=False)
    _vehicle: Vehicle | None = field(default=None, repr=False)
    # callable returning the TrackResponse when it is not held (cached results)
    _loader: object = field(default=None, repr=False, compare=False)
    # the automatic length the reference wheel decided (None: length given)
    domain: Domain | None = field(default=None, repr=False, compare=False)
    # the contact force during the run-in (before x = 0), for field snapshots
    # (a bogie's or a car's: one row per wheel)
    _q_run_in: np.ndarray | None = field(default=None, repr=False, compare=False)
    # a sprung vehicle's DOFs above the wheel: name -> (displacement [m],
    # acceleration [m/s^2]) histories, from the wheel up ('bogie', 'body');
    # empty for the one-mass oscillator
    sprung: dict = field(default_factory=dict, repr=False, compare=False)
    # the rail top's elevation under the wheel [m] (positive upward) when the
    # rail is not straight (`params.RailGeometry`), else None
    r: np.ndarray | None = field(default=None, repr=False, compare=False)
    _rail: RailGeometry | None = field(default=None, repr=False, compare=False)
    # a bogie's or a car's further wheels (`bogie.wheels_result`), each a dict of its
    # offset [m] behind the leading wheel and its histories Q, w, u, w_dot,
    # u_dot, P, P_const, w_const, w_dot_const, r (None: straight), as above;
    # empty for one wheel
    wheels: list = field(default_factory=list, repr=False, compare=False)

    def stage(self):
        """The vehicle-independent stage of this run, loaded on demand if cached:
        a `response.TrackResponse` for one wheel, a `wheels.WheelsResponse` for
        a bogie or a car."""
        if self._response is None and self._loader is not None:
            self._response = self._loader()
        if self._response is None:
            raise RuntimeError("this result carries no track response")
        return self._response

    def track_response(self) -> TrackResponse:
        """The one-wheel track response of this run (loaded on demand if cached)."""
        if not isinstance(self.stage(), TrackResponse):
            raise ValueError(
                "a run on several wheels has no one-wheel track response "
                "(`stage()` gives its wheels' response)"
            )
        return self._response

    @property
    def success(self) -> bool:
        return self.status == "ok"

    def power_spectrum(self):
        """(f [Hz], |Delta P~| [W s]) of P - P_const (Eq. 41)."""
        return spectrum(self.P - self.P_const, self.summary["dt"])

    def field(self, times, load: str = "oscillator", progress=None):
        """w(x, t) [m] on the grid at the given times (rounded to the time grid).

        Returns (x [m], t_used [s], w of shape (len(t), N+1)). `load` is
        'oscillator' (the computed Q) or 'constant' (Q0). After the wheel has left
        the domain (t > L/v) the load continues in the right domain with Q0 (w^L).
        A bogie's or a car's field is the beam under all its wheels (x and t the
        leading wheel's; the grid starts behind the last wheel).
        progress("field", fraction), if given, is called as the computation goes
        (an exception it raises stops it).
        """
        from .field import displacement_field

        return displacement_field(self, np.atleast_1d(times), load, progress)

    def columns(self, load: str = "oscillator") -> dict:
        """The CSV columns t, x, Q, w, u, w_dot, u_dot, P, P_const; for a sprung
        vehicle then u_<dof>, a_<dof> [m, m/s^2] of each DOF above the wheel
        ('bogie', 'body'; a bogie's 'bogie', 'bogie_pitch' [rad, rad/s^2],
        'body'); for a rail that is not straight then r [m], the rail top's
        elevation under the wheel (the compression is w + r - u); for a bogie or a car
        then Q_i, w_i, u_i, P_i of each further wheel i = 2, 3, ... (and
        r_i)."""
        if load == "constant":
            q = np.full_like(self.t, self.summary["Q0"])
            nan = np.full_like(self.t, np.nan)
            w, u, wd, ud, p = self.w_const, nan, self.w_dot_const, nan, self.P_const
        else:
            q, w, u, wd, ud, p = self.Q, self.w, self.u, self.w_dot, self.u_dot, self.P
        cols = {
            "t": self.t,
            "x": self.x,
            "Q": q,
            "w": w,
            "u": u,
            "w_dot": wd,
            "u_dot": ud,
            "P": p,
            "P_const": self.P_const,
        }
        for name, (y, a) in self.sprung.items():
            if load == "constant":
                y, a = np.full_like(self.t, np.nan), np.full_like(self.t, np.nan)
            cols[f"u_{name}"], cols[f"a_{name}"] = y, a
        if self.r is not None:
            cols["r"] = np.full_like(self.t, np.nan) if load == "constant" else self.r
        for i, wheel in enumerate(self.wheels, start=2):
            if load == "constant":
                nan = np.full_like(self.t, np.nan)
                q = np.full_like(self.t, self.summary["Q0"])
                w, u, p = wheel["w_const"], nan, wheel["P_const"]
            else:
                q, w, u, p = wheel["Q"], wheel["w"], wheel["u"], wheel["P"]
            cols.update({f"Q_{i}": q, f"w_{i}": w, f"u_{i}": u, f"P_{i}": p})
            if wheel["r"] is not None:
                r = np.full_like(self.t, np.nan) if load == "constant" else wheel["r"]
                cols[f"r_{i}"] = r
        return cols


def run_header(resp, v_ratio: float, x_tc: float) -> dict:
    """The summary's first keys, which describe the domain and the numerics
    (from a one-wheel `TrackResponse` or a bogie's `WheelsResponse`)."""
    meta, num = resp.meta, resp.numerics
    return {
        "solver_version": SOLVER_VERSION,
        "c_ph_min": meta["c_ph_min"],
        "c_ph_min_left": meta["c_ph_min_left"],
        "c_ph_min_right": meta["c_ph_min_right"],
        "f_cutoff_left": meta["f_cutoff_left"],
        "f_cutoff_right": meta["f_cutoff_right"],
        "v": resp.v,
        "v_ratio": v_ratio,
        "x_tc": x_tc,
        "length": resp.length,
        "dt": resp.dt,
        "dx": num.dx,
        "f_max": num.f_max,
        "n_steps": resp.n_steps - resp.n0,
        "run_in": resp.x0,
        "boundary_margin": meta.get("boundary_margin"),
        "n_lags": meta["n_lags"],
        "lag_s": meta["lag_s"],
        "n_freq_green": meta["n_freq_green"],
        "n_freq_initial": meta["n_freq_initial"],
    }


def rail_summary(rail: RailGeometry, r) -> dict:
    """The summary's 'rail' entry: the geometry's fields (a profile as its number
    of samples and extent) and the lowest and highest rail top met [m]."""
    out = {
        "dip_depth": rail.dip_depth,
        "dip_length": rail.dip_length,
        "dip_at": rail.dip_at,
        "profile_points": 0,
    }
    if rail.rail_profile is not None:
        ss = rail.rail_profile[0]
        out.update(profile_points=len(ss), profile_from=ss[0], profile_to=ss[-1])
    s0, s1 = rail.extent()
    out.update(extent=[s0, s1], r_min=float(np.min(r)), r_max=float(np.max(r)))
    return out


def sprung_report(susp, y, yd, acc, dt, freqs, e_vib, tail):
    """({name: (y, a)} of the DOFs above the wheels, and the summary's 'vehicle'
    entry) from a vehicle's histories (see `_sprung_histories`)."""
    hist = {
        name: (y[:, i].copy(), acc[:, i].copy())
        for i, name in enumerate(susp.names)
        if i not in susp.contacts
    }
    summary = {
        "dofs": list(susp.names),
        "natural_frequencies": [float(f) for f in freqs],
        "acceleration_max": {
            name: float(np.max(np.abs(a))) for name, (_, a) in hist.items()
        },
        "dissipated": float(np.trapezoid(susp.dissipation(yd), dx=dt)),
        "vibration_energy_end": e_vib,
        "energy_tail": float(tail),
    }
    return hist, summary
