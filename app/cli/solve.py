"""`transzone solve`: one run of the model, written to CSV (time histories) and
JSON (summary).
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path

from app.outputs import write_csv, write_json

from .exits import (
    EXIT_CODES_HELP,
    EXIT_INVALID,
    EXIT_IO,
    add_strict_argument,
    error,
    status_exit,
    warning,
)
from .options import (
    HelpFormatter,
    add_cache_arguments,
    add_case_arguments,
    add_refine_argument,
    case_from_args,
    check_output_path,
    flag_message,
    service_from_args,
)
from .progress import StageProgress, stderr_is_tty


def _vehicle_lines() -> str:
    from solver.presets import PRESETS

    return "\n".join(
        f"  {p.name:<11} {p.description} (Q0 = {p.vehicle.Q0 / 1e3:.1f} kN)"
        for p in PRESETS.values()
    )


VEHICLES = _vehicle_lines()
SOLVE_EPILOG = f"""\
The defaults are the soft-to-stiff case of Fig. 6 of the paper: p = 5,
v = 0.9 c_ph,min of the soft side, lt = 0.1 m, M = 750 kg, Q0 = 80 kN, transition
centre x_tc = 19 m, computational length chosen automatically.

CSV columns (header row, comma-separated, SI units; w and u positive upward):
  t [s], x = v t [m], Q contact force [N] (>= 0 pushes the beam down),
  w beam displacement under the wheel [m], u wheel displacement [m],
  w_dot, u_dot [m/s], P = -Q dw/dt power input [W], P_const the same for the
  moving constant load Q0 [W]. With --load constant the columns describe the
  moving constant load: Q = Q0, P = P_const, and u, u_dot are nan.
  A sprung vehicle (--vehicle) adds, for each mass above the wheel, its
  displacement u_<dof> [m] (less its suspension's static compression: the
  wheel's u in the static state) and acceleration a_<dof>
  [m/s^2]: u_bogie, a_bogie, u_body, a_body (a_body: the ride comfort).
  A rail that is not straight (--dip-depth, --rail) adds r [m], the rail top's
  elevation under the wheel (positive upward; the Hertz compression is
  w + r - u; nan with --load constant).
  A bogie or a car (--vehicle coach-bogie, coach-car, or "wheelbase" and
  "bogie_distance" in a vehicle file): the columns above are its leading
  wheel's; u_<dof>_pitch [rad] and a_<dof>_pitch [rad/s^2] are a frame's or
  the body's pitch (nose up; a car's frames are bogie_1 and bogie_2), and
  each further wheel i adds Q_i, w_i, u_i, P_i (and r_i): 2 for a bogie, 2-4
  for a car.

Tracks (docs/tracks.md): --track bridge adds a structure (--structure-length
between the centres of its two changes of stiffness), --slab-length an approach
slab of stiffness --slab-p k_soft (default sqrt(p) k_soft) before each stiff
side, --shape linear a linear ramp over --lt instead of Eq. (35) (--shape steps
a staircase of --steps equal jumps); --profile
FILE.csv a measured stiffness profile (columns x [m], k [N/m^2]) placed with the
start of its first change at --x-tc. The rail top: --dip-depth, --dip-length,
--dip-at (a (1 - cos) dip) and --rail FILE.csv (columns s [m] from x_tc, r [m]).

Vehicles (--vehicle NAME|FILE.json), each one wheel's share on one rail:
{VEHICLES}
  A JSON file gives the fields of solver.params.Vehicle in SI units (M, Q0,
  C_H, m_bogie, k_primary, c_primary, m_body, k_secondary, c_secondary; Q0
  defaults to the masses' weight); --mass and --q0 override the vehicle's.
  A bogie adds "wheelbase" [m] and "I_bogie" [kg m^2], the pitch inertia of
  the frame's share 2 m_bogie; a car then "bogie_distance" [m] between the
  bogies' centres and "I_body" [kg m^2], the pitch inertia of the body's
  share 4 m_body (docs/vehicles.md); --mass sets every wheel.

The stdout summary line and the JSON summary always describe the oscillator
run (q_max_ratio = max(Q)/Q0, ...); the JSON adds "inputs" (the parameter
objects used) and "load", and "vehicle": its "dofs" (wheel, bogie, body), the
sprung masses' "natural_frequencies" with the wheel held [Hz], their
"acceleration_max" [m/s^2], the energy their dashpots "dissipated" [J] and
"energy_tail" [J], how much energy_difference may still change while they ring
after the end of the run. A rail geometry adds "rail": its dip's fields, the
profile's number of samples ("profile_points") and range, its "extent" from
the transition centre [m], and the lowest and highest rail top under the wheel
("r_min", "r_max" [m]); "inputs" then holds "rail" too. A geometry that starts
before x = 0 moves an automatic transition (--x-tc auto) so that it starts
there. A bogie's or a car's summary describes the vehicle: q_max_ratio and q_min_ratio
are the extremes over its wheels, contact_loss the times any wheel is off the
rail, energy_difference the sum over the wheels, the status the worst
wheel's; "wheels" lists each wheel's "offset" [m], q_max_ratio, q_min_ratio,
contact_loss, energy_difference, resolution_level, status and message, and
the stdout line adds q_max_ratio_wheels. Its automatic length is the one-wheel
track's plus its last wheel's offset. Non-finite numbers are written to JSON as
null.

{EXIT_CODES_HELP}"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "solve",
        help="run one case and write its time histories (CSV) and summary (JSON)",
        description=(
            "Run one case: a wheel in Hertzian contact (the paper's loaded "
            "one-mass oscillator, or a sprung vehicle over it: --vehicle) moving "
            "at constant speed over a beam on a Kelvin foundation whose stiffness "
            "changes across a transition zone."
        ),
        epilog=SOLVE_EPILOG,
        formatter_class=HelpFormatter,
    )
    add_case_arguments(p)
    add_cache_arguments(p)
    o = p.add_argument_group("output")
    o.add_argument(
        "--load",
        choices=("oscillator", "constant"),
        default="oscillator",
        help="which load's histories go into the CSV",
    )
    o.add_argument(
        "--out",
        default="result.csv",
        metavar="FILE",
        help="CSV file of the time histories",
    )
    o.add_argument(
        "--json",
        default=None,
        metavar="FILE",
        help="also write the run's summary as JSON to FILE",
    )
    o.add_argument(
        "--quiet",
        action="store_true",
        help="no progress line on stderr (it is shown only on a terminal anyway)",
    )
    add_refine_argument(p, 0, "")
    add_strict_argument(p)
    p.set_defaults(func=cmd_solve)
    return p


def _summary_line(summary: dict, out: str, json_path: str | None) -> str:
    def num(key, fmt):
        value = summary.get(key)
        try:
            return format(float(value), fmt)
        except (TypeError, ValueError):
            return "nan"

    parts = [
        f"status={summary.get('status')}",
        f"q_max_ratio={num('q_max_ratio', '.6g')}",
        f"q_min_ratio={num('q_min_ratio', '.6g')}",
        f"contact_loss_events={len(summary.get('contact_loss') or [])}",
        f"energy_difference={num('energy_difference', '.6g')} J",
        f"elapsed={num('elapsed_s', '.2f')} s",
        f"csv={out}",
    ]
    if json_path is not None:
        parts.append(f"json={json_path}")
    wheels = summary.get("wheels")
    if wheels:  # a bogie: each wheel's, after the keys a script already reads
        ratios = ",".join(format(float(w["q_max_ratio"]), ".6g") for w in wheels)
        parts.append(f"q_max_ratio_wheels={ratios}")
    return " ".join(parts)


def cmd_solve(args: argparse.Namespace) -> int:
    from solver.params import ParameterError

    for path in (args.out, args.json):
        reason = check_output_path(path)
        if reason is not None:
            error(reason)
            return EXIT_INVALID
    if args.json is not None and Path(args.json).resolve() == Path(args.out).resolve():
        error("--out and --json must be different files")
        return EXIT_INVALID

    progress = None
    if not args.quiet and stderr_is_tty():
        progress = StageProgress()
    try:
        case = case_from_args(args)
        service = service_from_args(args)
        result = service.solve(case, progress=progress, refine=args.refine)
    except (ParameterError, ValueError) as exc:
        error(flag_message(exc))
        return EXIT_INVALID
    finally:
        if progress is not None:
            progress.close()

    summary = dict(result.summary)
    document = dict(summary)
    document["load"] = args.load
    document["inputs"] = {
        "track": asdict(case.track),
        "transition": asdict(case.transition),
        "vehicle": asdict(case.vehicle),
        "numerics": asdict(case.numerics),
    }
    if case.transition.profile is not None:  # the file, not its samples
        document["inputs"]["transition"]["profile"] = args.profile
    if not case.rail.straight:
        rail = asdict(case.rail)
        rail["rail_profile"] = args.rail  # the file, not its samples
        document["inputs"]["rail"] = rail
    try:
        write_csv(args.out, result.columns(args.load))
        if args.json is not None:
            write_json(args.json, document)
    except OSError as exc:
        error(f"cannot write the outputs: {exc}")
        return EXIT_IO

    status = summary.get("status", result.status)
    if status != "ok":
        warning(f"the run finished with status {status!r}: {result.message}")
    print(_summary_line(summary, args.out, args.json))
    return status_exit([status], args.strict)
