"""Frozen, validated parameter objects with the paper's Table 1 as defaults.

All quantities are in SI units and *not* scaled by EI (the solver scales internally,
as in the paper: rho = rho_bar / EI, k = k_bar / EI, c = c_bar / EI). Sign convention
of the whole package: the beam displacement w and the wheel displacement u are
positive upward; the dead load Q0 and the contact force Q push the beam down.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

DIRECTIONS = ("soft-to-stiff", "stiff-to-soft")
PROFILE_MAX_POINTS = 1_000_000  # samples of a measured stiffness or rail profile
# the form of each change of stiffness over its length lt (`Transition.shape`)
SHAPES = ("sine-squared", "linear", "steps")
MAX_STEPS = 50  # jumps of a stepped change of stiffness


class ParameterError(ValueError):
    """A parameter is outside its valid range; the message names it.

    `field` is the name of the offending dataclass field ('M', 'x_tc', ...), or
    None when the message is about several things at once. Field names in the
    message are in backticks, so that a front end can put its own spelling in
    their place (the command line writes `--mass` for `M`).
    """

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


def _check(name: str, value, lo: float, hi: float, unit: str, *, lo_open=False):
    """Raise ParameterError unless lo <(=) value <= hi (finite)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"`{name}` must be a number, got {value!r}.", name
        ) from None
    ok = math.isfinite(x) and (x > lo if lo_open else x >= lo) and x <= hi
    if not ok:
        left = "(" if lo_open else "["
        rng = f"{left}{lo:g}, {hi:g}]"
        u = f" {unit}" if unit else ""
        raise ParameterError(
            f"`{name}` = {value!r}{u} is outside its valid range {rng}{u}.", name
        )


def _canonical(obj) -> dict:
    """Sorted field dict with floats as repr-stable Python floats (cache keys)."""
    out = {}
    for f in sorted(fields(obj), key=lambda f: f.name):
        v = getattr(obj, f.name)
        if isinstance(v, (float, int, np.floating, np.integer)) and not isinstance(
            v, bool
        ):
            v = float(v)
        elif isinstance(v, tuple):
            v = [list(map(float, a)) for a in v]
        out[f.name] = v
    return out


@dataclass(frozen=True)
class Track:
    """Beam and soft-side foundation (Table 1).

    EI [N m^2], rho [kg/m] mass per unit length, k_soft [N/m^2] foundation stiffness of
    the soft side, zeta [-] foundation damping ratio: c(x) = 2 zeta sqrt(rho k(x))
    (Eq. 36).
    """

    EI: float = 6.42e6
    rho: float = 268.33
    k_soft: float = 83.33e6
    zeta: float = 0.25

    def __post_init__(self):
        _check("EI", self.EI, 0.0, 1e12, "N m^2", lo_open=True)
        _check("rho", self.rho, 0.0, 1e6, "kg/m", lo_open=True)
        _check("k_soft", self.k_soft, 0.0, 1e12, "N/m^2", lo_open=True)
        _check("zeta", self.zeta, 0.0, 0.95, "", lo_open=True)

    def damping(self, k):
        """Foundation damping c = 2 zeta sqrt(rho k) [N s/m^2] (Eq. 36)."""
        return 2.0 * self.zeta * np.sqrt(self.rho * np.asarray(k, dtype=float))

    def canonical(self) -> dict:
        return _canonical(self)


@dataclass(frozen=True)
class Transition:
    """Foundation-stiffness transition (the track's stiffness along x).

    p [-] stiffness ratio stiff/soft (stiff side = p * Track.k_soft); lt [m] length of
    each change of stiffness (the sine-squared transition of Eq. (35)), 0 for an
    abrupt jump; direction 'soft-to-stiff' or 'stiff-to-soft' (the wheel always
    moves in +x); x_tc [m] centre of the (first) change, None to place it
    automatically where the initial eigenfield has decayed (see
    Numerics.eigenfield_tol).

    shape [-]: the form of every change of stiffness over its length lt,
    'sine-squared' (Eq. 35), 'linear' (a straight ramp) or 'steps' (a staircase
    of `steps` equal jumps, the i-th at (i - 1/2) lt/steps into the change: a
    graded transition; its limit for many steps is the linear ramp).
    structure_length [m]: 0 for the paper's single transition; > 0 a structure
    (a bridge, a culvert): the stiffness changes back to the first side's
    structure_length after the first change (the centres of the two changes
    that far apart; >= lt). With direction 'stiff-to-soft' the structure is the
    soft stretch (a soft spot between stiff sides).
    slab_length [m]: 0 for none; > 0 an approach slab, an intermediate level of
    stiffness slab_p * k_soft (default sqrt(p): half way in logarithm) that
    long between the soft side and the stiff one (>= lt); with a structure, one
    at each end. The levels along +x, soft-to-stiff, with both: k_soft, slab,
    stiff (the structure), slab, k_soft; x_tc is the centre of the first change
    (`foundation.changes` lists them).

    profile: optional user-given stiffness profile as (x [m], k [N/m^2]) samples,
    or (x, k, zeta [-]) with the damping ratio per sample (c = 2 zeta sqrt(rho
    k) with zeta piecewise linear too; without it, Track.zeta everywhere),
    piecewise linear in between and constant beyond the first and last samples. It
    replaces Eq. (35) (p, lt, direction and the shape's fields are then ignored;
    the sides are its first and last values). It is placed with the start of its
    first change (the last sample of its leading run of equal k) at x_tc: its x
    may be any chainage.
    """

    p: float = 5.0
    lt: float = 0.1
    direction: str = "soft-to-stiff"
    x_tc: float | None = None
    profile: tuple | None = None
    shape: str = "sine-squared"
    structure_length: float = 0.0
    slab_length: float = 0.0
    slab_p: float | None = None
    steps: int = 4

    def __post_init__(self):
        if self.profile is None:
            _check("p", self.p, 1.0, 100.0, "")
            _check("lt", self.lt, 0.0, 100.0, "m")
            if self.direction not in DIRECTIONS:
                raise ParameterError(
                    f"`direction` = {self.direction!r} must be one of {DIRECTIONS}.",
                    "direction",
                )
            if self.shape not in SHAPES:
                raise ParameterError(
                    f"`shape` = {self.shape!r} must be one of {SHAPES}.", "shape"
                )
            for name in ("structure_length", "slab_length"):
                _check(name, getattr(self, name), 0.0, 1000.0, "m")
                length = getattr(self, name)
                if 0 < length < self.lt:
                    raise ParameterError(
                        f"`{name}` = {length!r} m must be 0 or at least `lt` = "
                        f"{self.lt!r} m (the changes of stiffness at its ends must "
                        "not overlap).",
                        name,
                    )
            if self.slab_p is not None:
                _check("slab_p", self.slab_p, 1.0, self.p, "")
            _check("steps", self.steps, 1, MAX_STEPS, "")
            if float(self.steps) != int(self.steps):
                raise ParameterError(
                    f"`steps` = {self.steps!r} must be a whole number of jumps.",
                    "steps",
                )
            object.__setattr__(self, "steps", int(self.steps))
        else:
            try:
                arrays = [np.asarray(a, dtype=float) for a in self.profile]
            except (TypeError, ValueError):
                arrays = []
            if len(arrays) not in (2, 3):
                raise ParameterError(
                    "`profile` must be (x [m], k [N/m^2]) or (x, k, zeta [-]) "
                    "samples: equal-length arrays.",
                    "profile",
                )
            xs, ks = arrays[:2]
            if any(a.ndim != 1 or a.shape != xs.shape for a in arrays) or xs.size < 2:
                raise ParameterError(
                    "`profile` must be 1-D arrays (x, k[, zeta]) of equal length >= 2.",
                    "profile",
                )
            if len(arrays) == 3 and not (
                np.all(np.isfinite(arrays[2]))
                and np.all(arrays[2] > 0)
                and np.all(arrays[2] <= 0.95)
            ):
                raise ParameterError(
                    "`profile` zeta samples must be in (0, 0.95].", "profile"
                )
            if not (np.all(np.isfinite(xs)) and np.all(np.diff(xs) > 0)):
                raise ParameterError(
                    "`profile` x samples must be finite and increasing.",
                    "profile",
                )
            if not (np.all(np.isfinite(ks)) and np.all(ks > 0)):
                raise ParameterError(
                    "`profile` k samples must be finite and > 0 N/m^2.",
                    "profile",
                )
            if xs.size > PROFILE_MAX_POINTS or xs[-1] - xs[0] > 1e4:
                raise ParameterError(
                    "`profile` must hold at most 1e6 samples over at most 1e4 m.",
                    "profile",
                )
            object.__setattr__(self, "profile", tuple(tuple(a) for a in arrays))
        if self.x_tc is not None:
            _check("x_tc", self.x_tc, 0.0, 1e4, "m", lo_open=True)
            if self.profile is None and self.x_tc - self.lt / 2 <= 0:
                raise ParameterError(
                    f"`x_tc` = {self.x_tc!r} m must exceed `lt`/2 = {self.lt / 2:g} m "
                    "so that the transition lies inside the computational domain.",
                    "x_tc",
                )

    @property
    def k_slab_ratio(self) -> float:
        """The approach slab's stiffness / k_soft [-] (slab_p, or sqrt(p))."""
        return math.sqrt(self.p) if self.slab_p is None else float(self.slab_p)

    def canonical(self) -> dict:
        # the paper's single sine-squared transition keeps the key it had
        # before the shapes; a profile makes the shape's fields irrelevant
        out = _canonical(self)
        if self.shape == "sine-squared" or self.profile is not None:
            del out["shape"]
        if self.shape != "steps" or self.profile is not None:
            del out["steps"]
        for name in ("structure_length", "slab_length"):
            if getattr(self, name) == 0 or self.profile is not None:
                del out[name]
        if self.slab_length == 0 or self.profile is not None:
            del out["slab_p"]
        elif out["slab_p"] is None:
            out["slab_p"] = self.k_slab_ratio
        return out


# The sprung stages above the wheel (`Vehicle`): their fields, units and ranges.
SPRUNG_FIELDS = {
    "m_bogie": ("kg", 1e5),
    "k_primary": ("N/m", 1e13),
    "c_primary": ("N s/m", 1e9),
    "m_body": ("kg", 1e6),
    "k_secondary": ("N/m", 1e13),
    "c_secondary": ("N s/m", 1e9),
}
# A bogie's and a car's fields (`Vehicle`), their units and ranges.
BOGIE_FIELDS = {
    "wheelbase": ("m", 10.0),
    "I_bogie": ("kg m^2", 1e6),
    "bogie_distance": ("m", 40.0),
    "I_body": ("kg m^2", 1e8),
}
WHEELBASE_MIN = 0.5  # m
# (mass, spring, dashpot) of each stage, from the wheel up
STAGES = (
    ("m_bogie", "k_primary", "c_primary"),
    ("m_body", "k_secondary", "c_secondary"),
)


@dataclass(frozen=True)
class Vehicle:
    """The vehicle over one wheel, and its speed.

    v_ratio [-] speed as a fraction of c_ph,min of the *soft* domain; M [kg] wheel
    (unsprung) mass; Q0 [N] static wheel load (pushes down); C_H [N/m^1.5] Hertz
    constant, Q = C_H d^1.5 for a penetration d = w - u >= 0 (Eq. 3).

    Above the wheel, optionally, a chain of sprung masses (the paper's loaded
    one-mass oscillator, Table 1, when m_bogie = 0): m_bogie [kg] the bogie
    frame's share over this wheel on the primary suspension (spring k_primary
    [N/m] and dashpot c_primary [N s/m] in parallel, between wheel and bogie), and
    m_body [kg] the car body's share on the secondary suspension (k_secondary
    [N/m], c_secondary [N s/m], between bogie and body); m_body = 0: no body
    stage. Q0 carries the weight of all of them (the static state); how it is
    split does not change the dynamics, which are linear about that state
    (docs/vehicles.md). A stage's spring and dashpot without its mass carry
    nothing dynamic and are ignored.

    A bogie (wheelbase > 0): the same shares, with both of its wheels on the
    rail. wheelbase [m] is the distance between them (the trailing wheel runs
    that far behind the leading one) and I_bogie [kg m^2] the pitch inertia of
    the frame's share on this rail. The frame's share is then 2 m_bogie on a
    primary (k_primary, c_primary) over each wheel, and the body's 2 m_body on
    a secondary of 2 k_secondary, 2 c_secondary at the frame's centre
    (`suspension.bogie_model`): each wheel carries Q0, and when both wheels
    move alike the bogie bounces as the one-wheel chain does. wheelbase = 0:
    one wheel (the paper's model and the chain above).

    A car (bogie_distance > 0, with wheelbase > 0): two such bogies whose
    centres are bogie_distance [m] apart, four wheels, and the body's share on
    this rail 4 m_body (pitch inertia I_body [kg m^2]) on both bogies'
    secondaries (`suspension.car_model`: the usual 10-DOF vertical model).
    """

    v_ratio: float = 0.9
    M: float = 750.0
    Q0: float = 80e3
    C_H: float = 1.1864e11
    m_bogie: float = 0.0
    k_primary: float = 0.0
    c_primary: float = 0.0
    m_body: float = 0.0
    k_secondary: float = 0.0
    c_secondary: float = 0.0
    wheelbase: float = 0.0
    I_bogie: float = 0.0
    bogie_distance: float = 0.0
    I_body: float = 0.0

    def __post_init__(self):
        _check("v_ratio", self.v_ratio, 0.0, 3.0, "", lo_open=True)
        _check("M", self.M, 0.0, 1e5, "kg", lo_open=True)
        _check("Q0", self.Q0, 0.0, 1e7, "N", lo_open=True)
        _check("C_H", self.C_H, 0.0, 1e14, "N/m^1.5", lo_open=True)
        for name, (unit, hi) in SPRUNG_FIELDS.items():
            _check(name, getattr(self, name), 0.0, hi, unit)
        for (mass, k, _), below in zip(STAGES, ("the wheel", "the bogie"), strict=True):
            if getattr(self, mass) > 0 and getattr(self, k) <= 0:
                raise ParameterError(
                    f"`{k}` must be > 0 N/m when `{mass}` = {getattr(self, mass)!r} "
                    f"kg > 0 (the spring that carries it on {below}).",
                    k,
                )
        if self.m_body > 0 and self.m_bogie == 0:
            raise ParameterError(
                f"`m_body` = {self.m_body!r} kg needs `m_bogie` > 0 kg (the body "
                "rests on the secondary suspension of a bogie).",
                "m_bogie",
            )
        for name, (unit, hi) in BOGIE_FIELDS.items():
            _check(name, getattr(self, name), 0.0, hi, unit)
        if self.wheelbase > 0:
            if self.wheelbase < WHEELBASE_MIN:
                raise ParameterError(
                    f"`wheelbase` = {self.wheelbase!r} m: 0 (one wheel) or in "
                    f"[{WHEELBASE_MIN:g}, {BOGIE_FIELDS['wheelbase'][1]:g}] m (the "
                    "distance between a bogie's two wheels).",
                    "wheelbase",
                )
            self._require(
                ("m_bogie", "kg"),
                ("I_bogie", "kg m^2"),
                by="wheelbase",
                what="the frame that carries the bogie's two wheels",
            )
        if self.bogie_distance > 0:
            if self.wheelbase == 0 or self.bogie_distance <= self.wheelbase:
                raise ParameterError(
                    f"`bogie_distance` = {self.bogie_distance!r} m: 0 (one bogie) "
                    f"or more than the `wheelbase` ({self.wheelbase!r} m, which "
                    "must be > 0 for a car), at most "
                    f"{BOGIE_FIELDS['bogie_distance'][1]:g} m (the distance between "
                    "the centres of a car's two bogies).",
                    "bogie_distance",
                )
            self._require(
                ("m_body", "kg"),
                ("I_body", "kg m^2"),
                by="bogie_distance",
                what="the car body that carries the two bogies",
            )

    def _require(self, *fields, by: str, what: str) -> None:
        """ParameterError naming the first of `fields` ((name, unit) pairs)
        that is not > 0, which the field `by` [m] > 0 needs (`what` it is)."""
        for name, unit in fields:
            if getattr(self, name) <= 0:
                raise ParameterError(
                    f"`{name}` must be > 0 {unit} when `{by}` = "
                    f"{getattr(self, by)!r} m > 0 ({what}).",
                    name,
                )

    @property
    def n_wheels(self) -> int:
        """1, 2 for a bogie (wheelbase > 0), 4 for a car (bogie_distance > 0)."""
        if self.bogie_distance > 0:
            return 4
        return 2 if self.wheelbase > 0 else 1

    @property
    def offsets(self) -> tuple:
        """How far each wheel runs behind the leading one [m]."""
        a, b = self.wheelbase, self.bogie_distance
        if b > 0:
            return (0.0, a, b, b + a)
        return (0.0, a) if a > 0 else (0.0,)

    @property
    def sprung(self) -> bool:
        """True when masses are sprung above the wheel (not the one-mass oscillator)."""
        return self.m_bogie > 0

    @property
    def total_mass(self) -> float:
        """M + m_bogie + m_body [kg]."""
        return self.M + self.m_bogie + self.m_body

    def canonical(self) -> dict:
        # A stage without mass transmits no dynamic force (its spring and dashpot
        # carry a constant share of Q0): the same physics, the same key. The
        # one-mass oscillator keeps the key it had before the sprung fields.
        out = _canonical(self)
        for mass, k, c in STAGES:
            if getattr(self, mass) == 0:
                for name in (mass, k, c):
                    del out[name]
        if self.wheelbase == 0:  # one wheel: the key it had before the bogie
            del out["wheelbase"], out["I_bogie"]
        if self.bogie_distance == 0:  # one bogie: the key it had before the car
            del out["bogie_distance"], out["I_body"]
        return out


RAIL_MAX = 0.1  # m: the largest |r| a rail geometry may have


@dataclass(frozen=True)
class RailGeometry:
    """The rail top's unevenness at rest, r(s) [m], positive upward (the paper's
    sign convention: a settlement dip has r < 0). It enters only the Hertz law:
    the compression under the wheel is w + r - u, so the track's response (the
    Green's function) does not depend on it.

    s [m] is the position relative to the transition centre x_tc (negative:
    before it; for a user stiffness profile, from the start of its first
    change, which is placed at x_tc).

    dip_depth [m]: depth of a (1 - cos) dip, r(s) = -dip_depth (1 - cos(2 pi
    (s - dip_at + dip_length/2) / dip_length)) / 2 over |s - dip_at| <=
    dip_length / 2 and 0 elsewhere; > 0 a trough (settlement), < 0 a hump, 0
    none. dip_length [m] its length, dip_at [m] its centre.
    rail_profile: optional measured profile (s [m], r [m]) samples, piecewise
    linear in between and constant beyond the first and last samples; added
    to the dip. The default (no dip, no profile) is the paper's straight rail.
    """

    dip_depth: float = 0.0
    dip_length: float = 5.0
    dip_at: float = 0.0
    rail_profile: tuple | None = None

    def __post_init__(self):
        _check("dip_depth", self.dip_depth, -RAIL_MAX, RAIL_MAX, "m")
        _check("dip_length", self.dip_length, 0.1, 1000.0, "m")
        _check("dip_at", self.dip_at, -1000.0, 1000.0, "m")
        if self.rail_profile is None:
            return
        try:
            ss, rs = (np.asarray(a, dtype=float) for a in self.rail_profile)
        except (TypeError, ValueError):
            raise ParameterError(
                "`rail_profile` must be a pair (s [m], r [m]) of equal-length arrays.",
                "rail_profile",
            ) from None
        size_ok = 2 <= ss.size <= PROFILE_MAX_POINTS
        if ss.ndim != 1 or ss.shape != rs.shape or not size_ok:
            raise ParameterError(
                "`rail_profile` must be two 1-D arrays (s, r) of equal length in "
                f"[2, {PROFILE_MAX_POINTS}].",
                "rail_profile",
            )
        if not (np.all(np.isfinite(ss)) and np.all(np.diff(ss) > 0)):
            raise ParameterError(
                "`rail_profile` s samples must be finite and increasing.",
                "rail_profile",
            )
        if not (np.all(np.isfinite(rs)) and np.all(np.abs(rs) <= RAIL_MAX)):
            raise ParameterError(
                f"`rail_profile` r samples must be finite and within +-{RAIL_MAX:g} m.",
                "rail_profile",
            )
        if np.abs(ss).max() > 1e4:
            raise ParameterError(
                "`rail_profile` s samples must lie within +-1e4 m of the transition.",
                "rail_profile",
            )
        object.__setattr__(self, "rail_profile", (tuple(ss), tuple(rs)))

    @property
    def straight(self) -> bool:
        """True for the paper's straight rail (no dip, no profile)."""
        return self.dip_depth == 0 and self.rail_profile is None

    def r(self, s):
        """The rail top's elevation [m] (positive upward) at s [m] from x_tc."""
        s = np.asarray(s, dtype=float)
        out = np.zeros_like(s)
        if self.dip_depth != 0:
            phase = (s - self.dip_at) / self.dip_length
            inside = np.abs(phase) < 0.5
            dip = -0.5 * self.dip_depth * (1.0 + np.cos(2.0 * np.pi * phase))
            out = np.where(inside, dip, out)
        if self.rail_profile is not None:
            out = out + np.interp(s, *self.rail_profile)
        return out

    def extent(self) -> tuple[float, float] | None:
        """(s0, s1) [m] outside which r is constant; None for the straight rail."""
        parts = []
        if self.dip_depth != 0:
            half = self.dip_length / 2
            parts.append((self.dip_at - half, self.dip_at + half))
        if self.rail_profile is not None:
            ss = self.rail_profile[0]
            parts.append((ss[0], ss[-1]))
        if not parts:
            return None
        return float(min(a for a, _ in parts)), float(max(b for _, b in parts))

    def canonical(self) -> dict:
        # no dip: its length and place do not matter (one key for all)
        out = _canonical(self)
        if self.dip_depth == 0:
            for name in ("dip_depth", "dip_length", "dip_at"):
                del out[name]
        if self.rail_profile is None:
            del out["rail_profile"]
        return out


@dataclass(frozen=True)
class Numerics:
    """Discretisation and tolerances.

    dx [m] grid step; f_max [Hz] truncation frequency of the inverse Laplace integral
    (the time step is dt = 1/(2 f_max)); length [m] computational length L, None for
    automatic; df [Hz] frequency step of the Green's function, None for automatic
    (2 pi/d_omega = `period_factor` times the lag span kept); sigma [1/s] real part of
    the Laplace variable; lag_tol [-] relative size of |g| along the path below which
    time lags are cut; eigenfield_tol [-] relative size of the initial eigenfield at the
    start of the transition when x_tc is automatic; settle_tol [-] allowed |Q/Q0 - 1|
    over the last stretch before L when L is automatic; substeps [-] time steps per
    Nyquist step 1/(2 f_max); 1 is the paper's rule and enough at 8 kHz, 2 halves
    the error of the linear-in-step quadrature at low f_max (docs/method.md).
    lag_taper [cycles]: the Green's function along the path keeps frequency f
    for lag_taper (1 kHz/f) periods of f (at least 4) and fades it out over twice
    that (`inversion.FrequencyGrid.lag_weights`): its high frequencies have
    cancelled by then, and the band of A^-1 and the sine sums then need them
    only at short lags (docs/method.md section 2); 0: every frequency at every
    lag, as before solver 0.4.
    """

    dx: float = 0.05
    f_max: float = 8000.0
    length: float | None = None
    df: float | None = None
    sigma: float = 2.0
    lag_tol: float = 3e-4
    eigenfield_tol: float = 1e-5
    settle_tol: float = 2e-3
    period_factor: float = 2.5
    substeps: int = 1
    lag_taper: float = 50.0

    def __post_init__(self):
        _check("dx", self.dx, 1e-3, 1.0, "m")
        _check("f_max", self.f_max, 100.0, 1e5, "Hz")
        if self.length is not None:
            _check("length", self.length, 1.0, 1e4, "m")
            if self.length / self.dx > 2e5:
                raise ParameterError(
                    "`length`/`dx` must not exceed 2e5 grid cells.", "length"
                )
        if self.df is not None:
            _check("df", self.df, 0.01, 1000.0, "Hz")
        _check("sigma", self.sigma, 0.0, 1e3, "1/s", lo_open=True)
        _check("lag_tol", self.lag_tol, 1e-12, 0.1, "")
        _check("eigenfield_tol", self.eigenfield_tol, 1e-12, 0.1, "")
        _check("settle_tol", self.settle_tol, 1e-8, 0.5, "")
        _check("period_factor", self.period_factor, 2.0, 100.0, "")
        _check("lag_taper", self.lag_taper, 0.0, 1e5, "cycles")
        if 0.0 < float(self.lag_taper) < 1.0:
            raise ParameterError(
                f"`lag_taper` = {self.lag_taper!r} cycles must be 0 (no taper) or "
                "in [1, 1e+05] cycles.",
                "lag_taper",
            )
        if not (
            isinstance(self.substeps, (int, np.integer)) and 1 <= self.substeps <= 8
        ):
            raise ParameterError(
                f"`substeps` = {self.substeps!r} must be an integer in [1, 8].",
                "substeps",
            )

    @property
    def dt(self) -> float:
        """Time step [s]: the Nyquist step 1/(2 f_max) divided by `substeps`."""
        return 0.5 / (self.f_max * self.substeps)

    def refined(self) -> Numerics:
        """The next finer resolution: dx halved and f_max doubled (so dt halves).

        Both at once: with f_max alone, the finite-difference beam would have fewer
        nodes per wavelength at the new top frequency. Raises ParameterError when
        that leaves the valid ranges (dx >= 1e-3 m, f_max <= 1e5 Hz).
        """
        return replace(self, dx=self.dx / 2.0, f_max=self.f_max * 2.0)

    def canonical(self) -> dict:
        return _canonical(self)


def as_dict(*objs) -> dict:
    """Plain-dict view of several parameter objects, for reports."""
    return {type(o).__name__: asdict(o) for o in objs}
