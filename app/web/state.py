"""The dashboard's case model: `CaseControls`, its URL form and the paper's presets.

`CaseControls` mirrors `cache.service.Case` (SI units, Table 1 defaults, the
paper's resolution as the solver's) and converts to it with `to_case`. The bounds of
the slider parameters are the ranges offered in the UI (`app.quantities.SLIDER_RANGES`);
the advanced parameters carry no bounds of their own, so that the solver's
validation (`solver.params`) is the only judge and its message is what the user
reads. No Panel import here: the model
is tested, and reused, without a server.
"""

from __future__ import annotations

import json
import math
import re
import urllib.parse
from collections.abc import Mapping

import param

from app.quantities import DEFAULT_STRUCTURE_LENGTH, SLIDER_RANGES
from cache.service import Case
from solver.params import DIRECTIONS, SHAPES, Numerics, ParameterError, Track
from solver.params import Transition
from solver.params import BOGIE_FIELDS, SPRUNG_FIELDS, RailGeometry, Vehicle
from solver.presets import PRESETS as VEHICLES

AUTO = "auto"  # URL and input spelling of "placed automatically" (None)
TRANSITION_TRACK, BRIDGE_TRACK, PROFILE_TRACK = "transition", "bridge", "profile"
TRACKS = {
    TRANSITION_TRACK: "the paper's transition",
    BRIDGE_TRACK: "a bridge (two transitions)",
    PROFILE_TRACK: "a measured stiffness profile (CSV)",
}
# the paper's track and straight rail, for a reset and the paper's cases
PAPER_TRACK = {"track": TRANSITION_TRACK, "rail_profile": None, "rail_profile_name": ""}

# Dashboard resolution: the paper's (the solver's defaults, dx 0.05 m, f_max 8 kHz),
# at which Fig. 6's brief loss of contact is resolved; a new track takes a few
# seconds on two cores, a new wheel on a known track a tenth of one. The draft
# resolution (dx 0.1 m, f_max 2 kHz) is about 5 times faster but flags most of
# the stiffer cases 'unresolved'; it is one choice in the advanced card.
DASHBOARD_DX = Numerics().dx
DASHBOARD_F_MAX = Numerics().f_max
DRAFT_DX = 0.1
DRAFT_F_MAX = 2000.0

# controls parameter -> (Case part, field of that part's dataclass)
CASE_FIELDS: dict[str, tuple[str, str]] = {
    "EI": ("track", "EI"),
    "rho": ("track", "rho"),
    "k_soft": ("track", "k_soft"),
    "zeta": ("track", "zeta"),
    "p": ("transition", "p"),
    "lt": ("transition", "lt"),
    "direction": ("transition", "direction"),
    "x_tc": ("transition", "x_tc"),
    "shape": ("transition", "shape"),
    "structure_length": ("transition", "structure_length"),
    "slab_length": ("transition", "slab_length"),
    "slab_p": ("transition", "slab_p"),
    "steps": ("transition", "steps"),
    "v_ratio": ("vehicle", "v_ratio"),
    "M": ("vehicle", "M"),
    "Q0": ("vehicle", "Q0"),
    "C_H": ("vehicle", "C_H"),
    **{name: ("vehicle", name) for name in SPRUNG_FIELDS},
    **{name: ("vehicle", name) for name in BOGIE_FIELDS},
    "dip_depth": ("rail", "dip_depth"),
    "dip_length": ("rail", "dip_length"),
    "dip_at": ("rail", "dip_at"),
    "dx": ("numerics", "dx"),
    "f_max": ("numerics", "f_max"),
    "length": ("numerics", "length"),
}
CASE_PARAMETERS = tuple(CASE_FIELDS)
MAIN_PARAMETERS = ("p", "v_ratio", "lt", "M", "direction", "structure_length")
# what a vehicle preset sets (solver.presets): the wheel, its load, the stages
VEHICLE_PARAMETERS = ("M", "Q0", "C_H", *SPRUNG_FIELDS, *BOGIE_FIELDS)
CUSTOM_VEHICLE = "custom"
ADVANCED_PARAMETERS = tuple(p for p in CASE_PARAMETERS if p not in MAIN_PARAMETERS)
URL_PARAMETERS = (*CASE_PARAMETERS, "load")

_PARTS = {
    "track": Track,
    "transition": Transition,
    "vehicle": Vehicle,
    "rail": RailGeometry,
}


class OptionalLength(param.Number):
    """A length [m], or None for "placed automatically" (written 'auto' in URLs)."""

    @classmethod
    def serialize(cls, value):
        return AUTO if value is None else value

    @classmethod
    def deserialize(cls, value):
        if value is None:
            return None
        if isinstance(value, str):
            text = value.strip().lower()
            if text in (AUTO, "null", "none", ""):
                return None
            return float(text)
        return value


class CaseControls(param.Parameterized):
    """Every input of one run, as the dashboard's widgets edit them (SI units)."""

    # -- the sliders
    p = param.Number(
        5.0,
        bounds=SLIDER_RANGES["p"],
        step=0.1,
        doc="Stiffness ratio stiff/soft p [-].",
    )
    v_ratio = param.Number(
        0.9,
        bounds=SLIDER_RANGES["v_ratio"],
        step=0.01,
        doc="Speed v / c_ph,min of the soft domain [-].",
    )
    lt = param.Number(
        0.1,
        bounds=SLIDER_RANGES["lt"],
        softbounds=(0.1, 10.0),
        step=0.1,
        doc="Length of the sine-squared transition l_t [m]; 0 is an abrupt jump.",
    )
    M = param.Number(
        750.0, bounds=SLIDER_RANGES["M"], step=10.0, doc="Wheel mass M [kg]."
    )
    direction = param.Selector(
        default="soft-to-stiff",
        objects=list(DIRECTIONS),
        doc="Direction of travel; the wheel always moves in +x.",
    )
    # -- advanced: no bounds here, the solver validates (Table 1 defaults)
    shape = param.Selector(
        default="sine-squared",
        objects=list(SHAPES),
        doc="Form of each change of stiffness: Eq. (35), a linear ramp or steps.",
    )
    structure_length = param.Number(
        0.0,
        bounds=SLIDER_RANGES["structure_length"],
        doc="Length of a structure (bridge, culvert) between the centres of its "
        "two changes of stiffness [m]; 0: the paper's single transition.",
    )
    slab_length = param.Number(
        0.0, doc="Length of an approach slab (an intermediate stiffness) [m]; 0: none."
    )
    steps = param.Integer(4, doc="Jumps of each change of stiffness (shape 'steps').")
    slab_p = OptionalLength(
        None,
        allow_None=True,
        doc="Stiffness ratio slab/soft [-]; None: sqrt(p).",
    )
    EI = param.Number(6.42e6, doc="Bending stiffness of the rail EI [N m^2].")
    rho = param.Number(268.33, doc="Mass of the rail per unit length rho [kg/m].")
    k_soft = param.Number(
        83.33e6, doc="Foundation stiffness of the soft domain k [N/m^2]."
    )
    zeta = param.Number(0.25, doc="Foundation damping ratio zeta [-] (Eq. 36).")
    Q0 = param.Number(80e3, doc="Static wheel load Q0 [N] (pushes the beam down).")
    C_H = param.Number(1.1864e11, doc="Hertz constant C_H [N/m^1.5] (Eq. 3).")
    m_bogie = param.Number(
        0.0, doc="Bogie share over the wheel m_bogie [kg]; 0: the one-mass oscillator."
    )
    k_primary = param.Number(0.0, doc="Primary suspension stiffness k_p [N/m].")
    c_primary = param.Number(0.0, doc="Primary suspension damping c_p [N s/m].")
    m_body = param.Number(0.0, doc="Car body share over the wheel m_body [kg].")
    wheelbase = param.Number(
        0.0,
        doc="Distance between a bogie's two wheels [m]; 0: one wheel (a bogie "
        "has both on the rail).",
    )
    I_bogie = param.Number(
        0.0, doc="Pitch inertia of the bogie frame's share on the rail [kg m^2]."
    )
    bogie_distance = param.Number(
        0.0,
        doc="Distance between the centres of a car's two bogies [m]; 0: one bogie.",
    )
    I_body = param.Number(
        0.0, doc="Pitch inertia of the car body's share on the rail [kg m^2]."
    )
    k_secondary = param.Number(0.0, doc="Secondary suspension stiffness k_s [N/m].")
    c_secondary = param.Number(0.0, doc="Secondary suspension damping c_s [N s/m].")
    dip_depth = param.Number(
        0.0,
        doc="Depth of a (1 - cos) dip of the rail top [m] (> 0: a settlement "
        "trough, < 0: a hump); 0: the paper's straight rail.",
    )
    dip_length = param.Number(5.0, doc="Length of the rail's dip [m].")
    dip_at = param.Number(
        0.0, doc="Centre of the dip from the transition centre [m] (< 0: before)."
    )
    # -- the vehicle preset the fields above hold ('custom' when edited); not in
    # the URL: the fields are
    vehicle = param.Selector(
        default="one-mass",
        objects=[*VEHICLES, CUSTOM_VEHICLE],
        doc="Vehicle over the wheel: a preset of solver.presets, or custom values.",
    )
    f_max = param.Number(
        DASHBOARD_F_MAX, doc="Truncation frequency f_max [Hz]; dt = 1/(2 f_max)."
    )
    dx = param.Number(DASHBOARD_DX, doc="Grid step dx [m].")
    x_tc = OptionalLength(
        19.0,
        allow_None=True,
        doc="Centre of the transition x_tc [m]; None places it where the initial "
        "eigenfield has decayed.",
    )
    length = OptionalLength(
        None,
        allow_None=True,
        doc="Computational length L [m]; None extends it until the wheel settles.",
    )
    # -- the track: the paper's transition, a structure (structure_length > 0)
    # or an uploaded stiffness profile; not in the URL (structure_length is,
    # and a link cannot carry a file)
    track = param.Selector(
        default=TRANSITION_TRACK,
        objects=list(TRACKS),
        doc="The track: the paper's single transition, a bridge (a structure), "
        "or a measured stiffness profile (an uploaded CSV).",
    )
    profile = param.Parameter(
        None, doc="The uploaded stiffness profile (x [m], k [N/m^2]), or None."
    )
    profile_name = param.String("", doc="The uploaded stiffness profile's file.")
    rail_profile = param.Parameter(
        None, doc="An uploaded measured rail profile (s [m], r [m]), or None."
    )
    rail_profile_name = param.String("", doc="The uploaded rail profile's file.")
    # -- output
    load = param.Selector(
        default="oscillator",
        objects=["oscillator", "constant"],
        doc="Which load's histories the CSV download holds (the plots show both).",
    )
    # -- feedback
    error = param.String(
        default="", doc="The solver's message for invalid inputs, '' when valid."
    )

    def to_case(self) -> Case:
        """The solver's Case of these values (raises solver.params.ParameterError)."""
        kwargs: dict[str, dict] = {part: {} for part in (*_PARTS, "numerics")}
        for name, (part, field) in CASE_FIELDS.items():
            kwargs[part][field] = _plain(getattr(self, name))
        numerics = Numerics(**kwargs.pop("numerics"))
        if self.track == PROFILE_TRACK:
            if self.profile is None:
                raise ParameterError(
                    "`profile`: upload a stiffness profile (a CSV file with "
                    "columns x [m], k [N/m^2]) or choose another track.",
                    "profile",
                )
            kwargs["transition"]["profile"] = self.profile
        kwargs["rail"]["rail_profile"] = self.rail_profile
        parts = {part: cls(**kwargs[part]) for part, cls in _PARTS.items()}
        return Case(numerics=numerics, **parts)

    def validate(self) -> Case | None:
        """The Case, or None with the solver's message in `error`."""
        try:
            case = self.to_case()
        except ParameterError as exc:
            self.error = str(exc)
            return None
        self.error = ""
        return case

    def values(self) -> dict:
        """The URL-synced values (case parameters and load) as a plain dict."""
        return {name: getattr(self, name) for name in URL_PARAMETERS}

    def reset(self) -> None:
        """Back to Table 1 and the paper's resolution (the Fig. 6 case)."""
        self.param.update(**defaults(), **PAPER_TRACK)

    def apply_preset(self, key: str) -> None:
        """Load one of PRESETS (every other value back to its default, the track
        the paper's with a straight rail; an uploaded stiffness profile stays
        loaded for the 'profile' track)."""
        self.param.update(**preset_values(key), **PAPER_TRACK)

    @param.depends("track", watch=True)
    def _set_track(self) -> None:
        # a bridge needs a structure, the paper's transition has none (an
        # uploaded profile stays loaded for when 'profile' is chosen again)
        if self.track == BRIDGE_TRACK and self.structure_length == 0:
            self.structure_length = DEFAULT_STRUCTURE_LENGTH
        elif self.track == TRANSITION_TRACK and self.structure_length != 0:
            self.structure_length = 0.0

    @param.depends("structure_length", watch=True)
    def _name_track(self) -> None:
        if self.track != PROFILE_TRACK:
            self.track = BRIDGE_TRACK if self.structure_length > 0 else TRANSITION_TRACK

    @param.depends("vehicle", watch=True)
    def _load_vehicle(self) -> None:
        # a preset's values replace the vehicle fields ('custom' keeps them)
        if self.vehicle in VEHICLES and vehicle_name(self.values()) != self.vehicle:
            self.param.update(**vehicle_values(self.vehicle))

    @param.depends(*VEHICLE_PARAMETERS, watch=True)
    def _name_vehicle(self) -> None:
        self.vehicle = vehicle_name(self.values())


def _plain(value):
    """Python float for numbers (a whole-number slider value comes back as int)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    return float(value)


def defaults() -> dict:
    """The default value of every URL parameter."""
    return {name: CaseControls.param[name].default for name in URL_PARAMETERS}


def error_field(message: str) -> str | None:
    """The parameter named in a solver message (`name` in backticks), if any."""
    match = re.search(r"`([A-Za-z_]+)`", message or "")
    if match is None:
        return None
    name = match.group(1)
    # the solver's field names equal the controls' names
    return name if name in CASE_FIELDS else None


# ------------------------------------------------------------------ URL form


def to_query(values: Mapping) -> dict[str, str]:
    """Query-string values of URL parameters, as `pn.state.location.sync` writes them.

    Numbers as JSON (``5.0``, ``83330000.0``), strings as they are, None as 'auto';
    unknown names are left out.
    """
    query = {}
    for name, value in values.items():
        if name not in URL_PARAMETERS:
            continue
        value = CaseControls.param[name].serialize(value)
        if value is None:
            continue
        query[name] = value if isinstance(value, str) else json.dumps(value)
    return query


def from_query(query: Mapping) -> dict:
    """Parameter values from query values (strings, or numbers already parsed).

    The inverse of `to_query`; unknown names are ignored. Raises ValueError naming
    the parameter when a value is not a number where one is expected; the
    bounds are checked when the values are applied to a CaseControls.
    """
    values = {}
    for name, raw in query.items():
        if name not in URL_PARAMETERS:
            continue
        par = CaseControls.param[name]
        if isinstance(par, param.Selector):
            values[name] = str(raw)
            continue
        try:
            value = par.deserialize(raw)
            if isinstance(value, str):
                value = float(value)
        except (TypeError, ValueError):
            raise ValueError(
                f"query parameter {name!r} = {raw!r} is not a number"
            ) from None
        if value is not None and not math.isfinite(value):
            raise ValueError(f"query parameter {name!r} = {raw!r} is not finite")
        values[name] = value
    return values


def apply_query(controls: CaseControls, query: Mapping) -> dict:
    """Apply URL values to `controls`, each on its own merit.

    A value that is not a number where one is expected, or that the controls'
    bounds refuse, is left out; the others are applied together. Returns the
    refused values {name: value as given (a number if it parsed)}.
    """
    accepted, refused = {}, {}
    for name, raw in query.items():
        if name not in URL_PARAMETERS:
            continue
        try:
            value = from_query({name: raw})[name]
        except ValueError:
            refused[name] = raw
            continue
        try:  # the bounds and objects are the class's: check on a scratch copy
            CaseControls().param.update({name: value})
        except ValueError:
            refused[name] = value
            continue
        if _plain(getattr(controls, name)) != value:
            accepted[name] = value
    if accepted:
        controls.param.update(**accepted)
    return refused


def sync_location(controls: CaseControls, location, defer=None) -> dict:
    """Keep `controls` and the page's URL (a `panel.io.location.Location`) in step.

    The URL's values are applied now (see `apply_query`), then every URL
    parameter is written back in the form of `to_query` (through `defer(fn)` if
    given: a served page takes URL changes only once it is loaded, so the
    dashboard passes `pn.state.onload`), and both directions follow each other
    from then on. The parsing is ours, not Panel's
    `Location.sync` (whose hand-over of strings to a parameter changed between
    Panel versions: 1.9.6 passes 'auto' raw to a Number). Only `location.search`,
    `location.update_query` and its `param.watch` are used. Returns the refused
    values of the URL as `apply_query` does.
    """
    syncing = False

    def query_of(search: str) -> dict:
        return dict(urllib.parse.parse_qsl((search or "").lstrip("?")))

    def from_url(event) -> None:
        if not syncing:
            apply_query(controls, query_of(event.new))

    def write(values: dict) -> None:
        nonlocal syncing
        syncing = True
        try:
            location.update_query(**to_query(values))
        finally:
            syncing = False

    refused = apply_query(controls, query_of(location.search))
    if defer is None:
        write(controls.values())
    else:
        defer(lambda: write(controls.values()))
    controls.param.watch(
        lambda *events: write({e.name: e.new for e in events}), list(URL_PARAMETERS)
    )
    location.param.watch(from_url, "search")
    return refused


# ------------------------------------------------------------------- presets

# key -> (label, values that differ from the defaults); all at the dashboard's
# resolution (the paper's, unless the user changed dx or f_max).
PRESETS: dict[str, tuple[str, dict]] = {
    "fig6-soft-to-stiff": (
        "Fig. 6 soft-to-stiff",
        {"p": 5.0, "direction": "soft-to-stiff", "x_tc": 19.0},
    ),
    "fig6-stiff-to-soft": (
        "Fig. 6 stiff-to-soft",
        {"p": 5.0, "direction": "stiff-to-soft", "x_tc": 11.0},
    ),
    "fig8-soft-to-stiff": (
        "Fig. 8 soft-to-stiff",
        {"p": 10.0, "direction": "soft-to-stiff", "x_tc": 26.0},
    ),
    "fig8-stiff-to-soft": (
        "Fig. 8 stiff-to-soft",
        {"p": 10.0, "direction": "stiff-to-soft", "x_tc": 15.0},
    ),
    "fig4-validation": (
        "Fig. 4 validation",
        {
            "p": 5.0,
            "lt": 0.0,
            "x_tc": 10.0,
            "v_ratio": 0.95,
            "length": 20.0,
        },
    ),
}


def vehicle_values(name: str) -> dict:
    """The VEHICLE_PARAMETERS of the vehicle preset `name` (solver.presets)."""
    veh = VEHICLES[name].vehicle
    return {p: float(getattr(veh, p)) for p in VEHICLE_PARAMETERS}


def vehicle_name(values: Mapping) -> str:
    """The vehicle preset whose fields `values` hold, else CUSTOM_VEHICLE."""
    for name in VEHICLES:
        if all(
            float(values[p]) == v
            for p, v in vehicle_values(name).items()
            if p in values
        ):
            return name
    return CUSTOM_VEHICLE


def preset_values(key: str) -> dict:
    """Every URL parameter's value for the preset `key` (KeyError if unknown)."""
    _, changes = PRESETS[key]
    return {**defaults(), **changes}
