"""`transzone export`: the paper's figures, one case or a saved sweep rendered
headlessly to PNG, with the data behind them (`app.export`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .exits import (
    EXIT_BROWSER,
    EXIT_INVALID,
    EXIT_IO,
    EXIT_NOT_OK,
    EXIT_OK,
    PROG,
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
    flag_message,
    number,
    service_from_args,
)
from .progress import CellProgress, StageProgress, stderr_is_tty


EXPORT_EPILOG = f"""\
What is written (in --out DIR, created if missing):
  --figure N / --all   figNN.png (the paper's panels side by side), figNN.csv
                       (long table: panel, curve, x_label, y_label, x, y; for
                       Figs. 10-15 one row per sweep cell), figNN.json (the
                       numbers the paper states about the figure, the runs and
                       their statuses) and, for Figs. 10-15, figNN.nc (NetCDF).
  --case               case.csv (the histories, columns as `{PROG} solve`),
                       case.json (summary), case_spectrum.csv (f [Hz], amp [J]),
                       case_field.csv (x [m], w [m] at four wheel positions;
                       a bogie's or a car's under all its wheels), and
                       case_force/displacement/velocity/power/spectrum/
                       stiffness/field.png.
  --sweep FILE         <stem>.csv and <stem>.nc (the cells), and per metric
                       <stem>_<metric>_heatmap.png and <stem>_<metric>_lines.png.

Figures: 2, 3, 4, 6, 7, 8, 9 (cases) and 10-15 (sweeps: 10/11 over l_t, 12/13
over v, 14/15 over p, both directions; two figures share one sweep). Fig. 5
answers the paper's question (does the vehicle model matter?) with transzone's
vehicle presets: Q_max/Q0 over l_t at 0.5 and 0.95 c_ph,min for the one-mass
oscillator and two sprung wheels (the paper's three-mass vehicle is not given).

Resolution (--figure, --all; for --case it replaces --dx/--f-max when given):
  draft   dx 0.1 m, f_max 2 kHz, 2-3 points per sweep curve (CI, previews)
  medium  dx 0.05 m, f_max 4 kHz, the full sweep grids
  paper   dx 0.05 m, f_max 8 kHz as in the paper (default), the full grids
Everything goes through the disk cache: a second export is fast.

PNG size: every panel is --width x --height CSS pixels and the PNG is that
times --scale, panels side by side (two per row): e.g. Fig. 6 (2 x 2 panels)
at the defaults is 1120 x 640 px. PNGs need Debian's chromium and
chromium-driver (/usr/bin/chromium, /usr/bin/chromedriver); --no-png writes
the data only.

exit codes:
  {EXIT_OK}  every run behind the figures finished 'ok'
  {EXIT_IO}  an output could not be written
  {EXIT_INVALID}  invalid input (a figure that is not reproduced, a parameter out of
     range, a sweep file that cannot be read, an unknown metric or axis)
  {EXIT_NOT_OK}  some run (or sweep cell) behind the figures has numbers in doubt
     (as for sweep; with --strict: did not finish 'ok'); the outputs are
     still written and a warning names it
  {EXIT_BROWSER}  Chromium or chromedriver is missing (the message names the package)
"""


def _figure_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a figure number, got {text!r}"
        ) from None


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "export",
        help="write the paper's figures, one case or a saved sweep as PNG + data",
        description=(
            "Render the paper's figures (or one case, or a saved sweep) headlessly "
            "to PNG with the data behind them as CSV/JSON/NetCDF."
        ),
        epilog=EXPORT_EPILOG,
        formatter_class=HelpFormatter,
    )
    what = p.add_argument_group("what to export (one of)")
    one = what.add_mutually_exclusive_group(required=True)
    one.add_argument(
        "--figure",
        type=_figure_number,
        action="append",
        metavar="N",
        help="a figure of the paper: 2-15 (repeatable; 5: the vehicle presets)",
    )
    one.add_argument("--all", action="store_true", help="all reproduced figures")
    one.add_argument(
        "--case",
        action="store_true",
        help="the case given by the case flags (as for `solve`)",
    )
    one.add_argument(
        "--sweep", metavar="FILE", help="a sweep saved by `sweep` (.nc or .csv)"
    )
    o = p.add_argument_group("output")
    o.add_argument("--out", default="figures", metavar="DIR", help="output directory")
    o.add_argument(
        "--resolution",
        choices=("draft", "medium", "paper"),
        default=None,
        help="numerics of the figures (default: paper; see below)",
    )
    o.add_argument(
        "--width", type=int, default=560, metavar="PX", help="panel width [CSS px]"
    )
    o.add_argument(
        "--height", type=int, default=320, metavar="PX", help="panel height [CSS px]"
    )
    o.add_argument(
        "--scale", type=number, default=1.0, metavar="S", help="PNG pixels per CSS px"
    )
    o.add_argument("--no-png", action="store_true", help="write the data only")
    o.add_argument(
        "--metric",
        action="append",
        default=None,
        metavar="NAME",
        help="--sweep: a metric to draw (repeatable; default: all in the file)",
    )
    o.add_argument(
        "--x", default=None, metavar="NAME", help="--sweep: horizontal axis (last dim)"
    )
    o.add_argument(
        "--y",
        default=None,
        metavar="NAME",
        help="--sweep: vertical axis of the heatmap, lines of the line plot",
    )
    o.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="processes for the sweep cells of Figs. 10-15 (1: in this process)",
    )
    o.add_argument(
        "--quiet",
        action="store_true",
        help="no progress on stderr (it is shown only on a terminal anyway)",
    )
    add_case_arguments(p)
    add_cache_arguments(p)
    add_refine_argument(
        p,
        None,
        "Default: 1 for --figure/--all (the transition runs and sweep cells; the "
        "limit cases of Figs. 2-4 study the resolution and are never refined), 0 "
        "for --case (as solve).",
    )
    add_strict_argument(p)
    p.set_defaults(func=cmd_export)
    return p


def _export_figures(args) -> list[int]:
    """The figure numbers asked for; ValueError for one not reproduced."""
    from app.figures.paper import FIGURES, NOT_REPRODUCED

    if args.all:
        return list(FIGURES)
    numbers = []
    for n in args.figure:
        if n in NOT_REPRODUCED:
            raise ValueError(f"--figure {n}: not reproduced: {NOT_REPRODUCED[n]}")
        if n not in FIGURES:
            raise ValueError(
                f"--figure {n}: the reproduced figures are "
                f"{', '.join(map(str, FIGURES))}"
            )
        if n not in numbers:
            numbers.append(n)
    return numbers


def cmd_export(args: argparse.Namespace) -> int:
    from app.export import (
        BrowserMissing,
        ExportError,
        Exporter,
        ensure_dir,
        export_case,
        export_paper_figure,
        export_sweep,
    )
    from solver.params import ParameterError

    try:
        for flag in ("width", "height"):
            if getattr(args, flag) < 16:
                raise ValueError(f"--{flag} {getattr(args, flag)}: must be >= 16 px")
        if not args.scale > 0:
            raise ValueError(f"--scale {args.scale:g}: must be positive")
        if args.workers < 1:
            raise ValueError(f"--workers {args.workers}: must be >= 1")
        numbers = _export_figures(args) if (args.all or args.figure) else []
        if args.case and args.resolution is not None:
            from app.figures.paper import RESOLUTIONS

            res = RESOLUTIONS[args.resolution]
            args.dx, args.f_max = res.dx, res.f_max
        case = case_from_args(args) if args.case else None
        if args.sweep is not None and not Path(args.sweep).is_file():
            raise ValueError(f"--sweep {args.sweep!r}: no such file")
        service = service_from_args(args)
    except (ParameterError, ValueError) as exc:
        error(flag_message(exc))
        return EXIT_INVALID
    exporter = None if args.no_png else Exporter(scale=args.scale)
    try:
        if exporter is not None:
            exporter.check()
        out = ensure_dir(args.out)
    except BrowserMissing as exc:
        error(str(exc))
        return EXIT_BROWSER
    except OSError as exc:
        error(f"cannot create {args.out!r}: {exc}")
        return EXIT_IO

    tty = not args.quiet and stderr_is_tty()
    resolution = args.resolution or "paper"
    refine = args.refine if args.refine is not None else (0 if case else 1)
    executor = "serial" if args.workers == 1 else None
    done = []
    try:
        if case is not None:
            progress = StageProgress(sys.stderr) if tty else None
            try:
                done.append(
                    export_case(
                        case,
                        out,
                        service,
                        exporter,
                        args.width,
                        args.height,
                        progress,
                        refine=refine,
                    )
                )
            finally:
                if progress is not None:
                    progress.close()
        elif args.sweep is not None:
            done += export_sweep(
                args.sweep,
                out,
                exporter,
                args.width,
                args.height,
                metrics=args.metric,
                x=args.x,
                y=args.y,
            )
        else:
            from app.figures.paper import SWEEP_FIGURES, sweep_size

            sweeps: dict = {}
            for n in numbers:
                progress = bar = None
                key = SWEEP_FIGURES.get(n, (None,))[0]
                if tty and key is not None and key not in sweeps:
                    bar = CellProgress(
                        sys.stderr, sweep_size(n, resolution), label=f"fig{n:02d}"
                    )
                    bar.render()
                elif tty:
                    progress = StageProgress(sys.stderr)
                try:
                    done.append(
                        export_paper_figure(
                            n,
                            out,
                            resolution,
                            service,
                            exporter,
                            args.width,
                            args.height,
                            progress=progress,
                            on_result=(lambda i, v, row, b=bar: b.update(row))
                            if bar is not None
                            else None,
                            sweeps=sweeps,
                            executor=executor,
                            refine=refine,
                        )
                    )
                finally:
                    for p in (progress, bar):
                        if p is not None:
                            p.close()
                print(_export_line(done[-1]), flush=True)
    except BrowserMissing as exc:
        error(str(exc))
        return EXIT_BROWSER
    except ExportError as exc:
        error(str(exc))
        return EXIT_IO
    except OSError as exc:
        error(f"cannot write the outputs: {exc}")
        return EXIT_IO
    except (ParameterError, ValueError) as exc:
        error(flag_message(exc))
        return EXIT_INVALID
    finally:
        if exporter is not None:
            exporter.close()
    if case is not None or args.sweep is not None:
        for item in done:
            print(_export_line(item))
    for item in done:
        for text in item.warnings:
            warning(f"{item.name}: {text}")
    return status_exit([st for item in done for st in item.statuses], args.strict)


def _export_line(item) -> str:
    parts = [item.name]
    if item.png_size is not None:
        parts.append(f"png={item.png_size[0]}x{item.png_size[1]}px")
    parts.append(f"files={','.join(item.files)}")
    if item.not_ok:
        parts.append(f"not_ok={item.not_ok}")
    parts.append(f"elapsed={item.elapsed_s:.2f} s")
    return " ".join(parts)
