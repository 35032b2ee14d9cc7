"""The options the commands share: the case and numerics flags, the cache flags,
number parsing, output-path checks and input-error messages in the user's words.

`flag_message` rewrites the solver's backticked field names (`M`) as the flag the
user typed (`--mass`), using `FIELD_FLAGS`. The solver and the cache are imported
only when a command runs (`case_from_args`, `service_from_args`).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keep the epilog's layout; show defaults where an option has one."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (
            "%(default)" not in text
            and action.default not in (None, argparse.SUPPRESS, False)
            and action.option_strings
        ):
            text += " (default: %(default)s)"
        return text


def number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def number_or_auto(text: str) -> float | None:
    """A float in metres, or 'auto' (None: automatic placement)."""
    if text.strip().lower() == "auto":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number in metres or 'auto', got {text!r}"
        ) from None


def check_output_path(path: str | None) -> str | None:
    """None if the file can be created, else the reason."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        return f"cannot write {path!r}: it is a directory"
    if not p.parent.is_dir():
        return f"cannot write {path!r}: directory {str(p.parent)!r} does not exist"
    return None


# The flag of each case field, so that an input error names what the user typed
# (the solver's ParameterError names the field in backticks: `M`).
FIELD_FLAGS = {
    "direction": "--direction",
    "p": "--p",
    "v_ratio": "--v-ratio",
    "lt": "--lt",
    "M": "--mass",
    "Q0": "--q0",
    "vehicle": "--vehicle",
    "x_tc": "--x-tc",
    "length": "--length",
    "f_max": "--f-max",
    "dx": "--dx",
    "lag_taper": "--lag-taper",
    "dip_depth": "--dip-depth",
    "dip_length": "--dip-length",
    "dip_at": "--dip-at",
    "rail_profile": "--rail",
    "shape": "--shape",
    "structure_length": "--structure-length",
    "slab_length": "--slab-length",
    "slab_p": "--slab-p",
    "steps": "--steps",
    "profile": "--profile",
}


def flag_message(exc: BaseException, names: dict | None = None) -> str:
    """The message of an input error with each backticked case field written as
    its flag (or as `names` gives it, e.g. a sweep axis as the user spelled it).
    Other errors (already in the user's words) are left as they are."""
    from solver.params import ParameterError

    if not isinstance(exc, ParameterError):
        return str(exc)
    names = FIELD_FLAGS if names is None else {**FIELD_FLAGS, **names}
    return re.sub(
        r"`([A-Za-z_][A-Za-z_0-9]*)`",
        lambda m: f"`{names.get(m[1], m[1])}`",
        str(exc),
    )


def add_case_arguments(p: argparse.ArgumentParser) -> None:
    """The case and numerics flags shared by `solve`, `sweep` and `export`."""
    g = p.add_argument_group("case")
    g.add_argument(
        "--direction",
        choices=("soft-to-stiff", "stiff-to-soft"),
        default="soft-to-stiff",
        help="direction of travel across the transition",
    )
    g.add_argument(
        "--p",
        type=number,
        default=5.0,
        metavar="P",
        help="stiffness ratio stiff/soft [-], in [1, 100]",
    )
    g.add_argument(
        "--v-ratio",
        type=number,
        default=0.9,
        metavar="R",
        help="speed as a fraction of c_ph,min of the soft side [-], in (0, 3]",
    )
    g.add_argument(
        "--lt",
        type=number,
        default=0.1,
        metavar="M",
        help="length of the sine-squared transition [m], 0 for a jump",
    )
    g.add_argument(
        "--track",
        choices=("transition", "bridge"),
        default="transition",
        help="the paper's single change of stiffness, or a structure (a bridge, "
        "a culvert: the stiffness changes back after --structure-length)",
    )
    g.add_argument(
        "--structure-length",
        type=number,
        default=None,
        metavar="M",
        help="with --track bridge: the distance between the centres of its two "
        "changes of stiffness [m], at least --lt (default: 20)",
    )
    g.add_argument(
        "--shape",
        choices=("sine-squared", "linear", "steps"),
        default="sine-squared",
        help="the form of every change of stiffness over --lt: the paper's Eq. "
        "(35), a linear ramp, or a staircase of --steps equal jumps",
    )
    g.add_argument(
        "--steps",
        type=number,
        default=4,
        metavar="N",
        help="with --shape steps: the jumps of each change, in [1, 50]",
    )
    g.add_argument(
        "--slab-length",
        type=number,
        default=0.0,
        metavar="M",
        help="an approach slab before the stiff side (one at each end of a "
        "bridge): an intermediate stiffness that long [m] (0: none)",
    )
    g.add_argument(
        "--slab-p",
        type=number,
        default=None,
        metavar="P",
        help="the slab's stiffness / the soft side's [-], in [1, --p] "
        "(default: sqrt(p))",
    )
    g.add_argument(
        "--profile",
        default=None,
        metavar="FILE.csv",
        help="a measured stiffness profile k(x): a CSV file with columns x [m] "
        "and k [N/m^2] (piecewise linear, constant beyond its ends); it replaces "
        "--p, --lt, --direction and the shape, and is placed with the start of "
        "its first change at --x-tc",
    )
    g.add_argument(
        "--vehicle",
        default=None,
        metavar="NAME|FILE.json",
        help="the vehicle over the wheel: a preset (one-mass, coach, high-speed; "
        "`transzone solve --help` lists them) or a JSON file of its fields "
        "(default: the paper's one-mass oscillator, 750 kg under 80 kN)",
    )
    g.add_argument(
        "--mass",
        type=number,
        default=None,
        metavar="KG",
        help="wheel mass M [kg] (default: the vehicle's; 750 for the one-mass "
        "oscillator)",
    )
    g.add_argument(
        "--q0",
        type=number,
        default=None,
        metavar="N",
        help="static wheel load Q0 [N], pushes the beam down (default: the "
        "vehicle's; 80000 for the one-mass oscillator)",
    )
    g.add_argument(
        "--x-tc",
        type=number_or_auto,
        default=19.0,
        metavar="M",
        help="centre of the transition [m], or 'auto' to place it where the "
        "initial eigenfield has decayed",
    )
    r = p.add_argument_group(
        "rail geometry (the rail top's unevenness at rest; default: straight)"
    )
    r.add_argument(
        "--dip-depth",
        type=number,
        default=0.0,
        metavar="M",
        help="depth of a (1 - cos) dip of the rail top [m] (> 0: the rail is "
        "lower, a settlement trough; < 0: a hump; 0.005 is 5 mm), in [-0.1, 0.1]",
    )
    r.add_argument(
        "--dip-length",
        type=number,
        default=5.0,
        metavar="M",
        help="length of the dip [m], in [0.1, 1000]",
    )
    r.add_argument(
        "--dip-at",
        type=number,
        default=0.0,
        metavar="M",
        help="centre of the dip from the transition centre [m] (negative: before it)",
    )
    r.add_argument(
        "--rail",
        default=None,
        metavar="FILE.csv",
        help="a measured rail profile: a CSV file with columns s (from the "
        "transition centre) [m] and r (elevation, positive upward) [m], added "
        "to the dip",
    )
    n = p.add_argument_group("numerics")
    n.add_argument(
        "--length",
        type=number_or_auto,
        default=None,
        metavar="M",
        help="computational length L [m] (default: automatic, extended until "
        "the contact force settles; 'auto' is accepted too)",
    )
    n.add_argument(
        "--f-max",
        type=number,
        default=8000.0,
        metavar="HZ",
        help="truncation frequency [Hz] (time step 1/(2 f_max) per substep)",
    )
    n.add_argument(
        "--dx",
        type=number,
        default=0.05,
        metavar="M",
        help="grid step [m]",
    )
    n.add_argument(
        "--lag-taper",
        type=number,
        default=50.0,
        metavar="CYCLES",
        help="the Green's function along the path keeps frequency f for CYCLES "
        "(1 kHz/f) of its periods (at least 4), then fades it out; 0: every "
        "frequency at every lag, as before solver 0.4 (default: 50)",
    )


def case_from_args(args: argparse.Namespace):
    """cache.service.Case from the case flags (raises ParameterError, or a
    ValueError naming the vehicle or rail profile file)."""
    from dataclasses import replace

    from app.profiles import load_rail_profile, load_stiffness_profile
    from app.vehicles import load_vehicle
    from cache.service import Case
    from solver.params import Numerics, RailGeometry, Track, Transition, Vehicle

    structure = _structure_length(args)
    stiffness_file = getattr(args, "profile", None)
    stiffness = (
        None if stiffness_file is None else load_stiffness_profile(stiffness_file)
    )
    rail_file = getattr(args, "rail", None)
    profile = None if rail_file is None else load_rail_profile(rail_file)
    spec = getattr(args, "vehicle", None)
    vehicle = Vehicle() if spec is None else load_vehicle(spec)[0]
    given = {"M": args.mass, "Q0": args.q0}
    vehicle = replace(
        vehicle,
        v_ratio=args.v_ratio,
        **{k: v for k, v in given.items() if v is not None},
    )
    return Case(
        track=Track(),
        transition=Transition(
            p=args.p,
            lt=args.lt,
            direction=args.direction,
            x_tc=args.x_tc,
            shape=getattr(args, "shape", "sine-squared"),
            structure_length=structure,
            slab_length=getattr(args, "slab_length", 0.0),
            slab_p=getattr(args, "slab_p", None),
            steps=getattr(args, "steps", 4),
            profile=stiffness,
        ),
        vehicle=vehicle,
        numerics=Numerics(
            dx=args.dx,
            f_max=args.f_max,
            length=args.length,
            lag_taper=getattr(args, "lag_taper", Numerics().lag_taper),
        ),
        rail=RailGeometry(
            dip_depth=getattr(args, "dip_depth", 0.0),
            dip_length=getattr(args, "dip_length", 5.0),
            dip_at=getattr(args, "dip_at", 0.0),
            rail_profile=profile,
        ),
    )


def _structure_length(args) -> float:
    """--structure-length for --track bridge (ValueError naming both flags if it
    comes without it, or if --profile replaces the bridge)."""
    from app.quantities import DEFAULT_STRUCTURE_LENGTH

    track = getattr(args, "track", "transition")
    given = getattr(args, "structure_length", None)
    if track == "bridge" and getattr(args, "profile", None) is not None:
        raise ValueError(
            "`--profile` replaces the track's shape: give the bridge in the "
            "profile file, or drop `--track bridge`"
        )
    if track != "bridge":
        if given is not None:
            raise ValueError(
                f"`--structure-length` = {given:g} m needs `--track bridge` (the "
                "paper's single transition has no structure)"
            )
        return 0.0
    return DEFAULT_STRUCTURE_LENGTH if given is None else given


def add_cache_arguments(p: argparse.ArgumentParser) -> None:
    """--no-cache, --cache-dir, --cache-size (shared by the cached commands)."""
    c = p.add_argument_group("cache")
    c.add_argument(
        "--no-cache",
        action="store_true",
        help="compute without reading or writing the disk cache",
    )
    c.add_argument(
        "--cache-dir",
        default=None,
        metavar="DIR",
        help="cache directory (default: $TRANSZONE_CACHE_DIR or ~/.cache/transzone)",
    )
    c.add_argument(
        "--cache-size",
        type=number,
        default=None,
        metavar="MIB",
        help="size limit of the track-response layer [MiB] (default: "
        "$TRANSZONE_CACHE_SIZE_MB or 4096)",
    )
    c.add_argument(
        "--cache-results-size",
        type=number,
        default=None,
        metavar="MIB",
        help="size limit of the finished-results layer [MiB] (default: "
        "$TRANSZONE_CACHE_RESULTS_MB or 1024)",
    )


def service_from_args(args: argparse.Namespace):
    """The cached solver service configured by the cache flags."""
    from cache.service import SolverService

    return SolverService(
        directory=getattr(args, "cache_dir", None),
        responses_mb=getattr(args, "cache_size", None),
        results_mb=getattr(args, "cache_results_size", None),
        enabled=not getattr(args, "no_cache", False),
    )


def refine_count(text: str) -> int:
    """--refine N: an integer in [0, cache.service.MAX_REFINE]."""
    from cache.service import MAX_REFINE

    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer in [0, {MAX_REFINE}], got {text!r}"
        ) from None
    if not 0 <= n <= MAX_REFINE:
        raise argparse.ArgumentTypeError(
            f"{n} is outside [0, {MAX_REFINE}] (each refinement costs about 8 "
            "times the run before it)"
        )
    return n


def add_refine_argument(p: argparse.ArgumentParser, default, what: str) -> None:
    """--refine N: rerun an 'unresolved' run at dx/2 and 2 f_max, up to N times."""
    p.add_argument(
        "--refine",
        type=refine_count,
        default=default,
        metavar="N",
        help="rerun a run that is 'unresolved' at the next finer resolution (dx "
        "halved, f_max doubled; about 8 times the cost), up to N times; the JSON "
        f"says 'refinements' and the dx and f_max used. {what}",
    )
