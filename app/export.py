"""Headless export of Bokeh figures: PNG through Debian's Chromium, data as CSV.

    with Exporter(scale=2) as ex:          # one browser for every figure of the call
        ex.png(layout, "out/fig06.png")    # -> (width, height) of the PNG in pixels
    write_table("out/fig06.csv", {"x": x, "Q": Q})  # app.outputs

PNGs go through `bokeh.io.export_png` with a Selenium Chrome driver on
/usr/bin/chromium and /usr/bin/chromedriver (or $TRANSZONE_CHROMIUM and
$TRANSZONE_CHROMEDRIVER; headless, and --no-sandbox, as root needs). The
driver is started on first use, reused for all figures of the Exporter and
guarded by a lock (a driver is not thread-safe). A PNG is the layout's CSS size
times `scale` pixels: a figure exported with width W and height H at scale s is
(W s) x (H s) pixels; layouts (grids of panels) keep the sizes of their
figures. The toolbar is hidden for publication.

Missing browser pieces raise `BrowserMissing`, whose one-line message names
the Debian package to install (`chromium`, `chromium-driver`).

Jobs of `transzone export` (each returns a `Written` record): `export_paper_figure`
(app.figures.paper), `export_case` (the dashboard's figures of app.figures.run plus
the field snapshots) and `export_sweep` (app.figures.sweeps of a saved sweep).

Depends on bokeh and selenium (imported when a PNG is made); no Panel.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.outputs import write_json, write_table

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
# elsewhere: TRANSZONE_CHROMIUM, TRANSZONE_CHROMEDRIVER (read when an Exporter is made)
ENV_CHROMIUM, ENV_CHROMEDRIVER = "TRANSZONE_CHROMIUM", "TRANSZONE_CHROMEDRIVER"
# the network is closed and the user may be root: no sandbox, no background fetches
CHROME_ARGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
)
EXPORT_TIMEOUT_S = 30
INSTALL_HINT = "apt-get install -y chromium chromium-driver fonts-liberation"


class ExportError(RuntimeError):
    """A figure could not be exported (the message is one line)."""


class BrowserMissing(ExportError):
    """Chromium or chromedriver is not installed where expected."""


def check_browser(chromium: str = CHROMIUM, chromedriver: str = CHROMEDRIVER):
    """Raise BrowserMissing naming the Debian package of every missing piece."""
    missing = [
        (path, package)
        for path, package in ((chromium, "chromium"), (chromedriver, "chromium-driver"))
        if not (os.path.isfile(path) and os.access(path, os.X_OK))
    ]
    if missing:
        paths = " and ".join(path for path, _ in missing)
        packages = " and ".join(f"`{package}`" for _, package in missing)
        noun = "package" if len(missing) == 1 else "packages"
        raise BrowserMissing(
            f"{paths} not found: install the Debian {noun} {packages} ({INSTALL_HINT})"
        )


def make_driver(
    chromium: str = CHROMIUM, chromedriver: str = CHROMEDRIVER, scale: float = 1.0
):
    """A headless Selenium Chrome driver on Debian's Chromium whose device pixel
    ratio is `scale` (what export_png's scale_factor requires)."""
    check_browser(chromium, chromedriver)
    from selenium import webdriver
    from selenium.common.exceptions import WebDriverException
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in CHROME_ARGS:
        opts.add_argument(arg)
    opts.add_argument(f"--force-device-scale-factor={float(scale):g}")
    try:
        return webdriver.Chrome(service=Service(chromedriver), options=opts)
    except WebDriverException as exc:
        first = (exc.msg or str(exc)).strip().splitlines()[0]
        raise ExportError(f"cannot start Chromium ({chromium}): {first}") from None


def _fix_size(obj, width, height) -> None:
    """Fixed CSS size and no toolbar for every plot of `obj` (a figure or layout)."""
    from bokeh.models import Plot

    plots = [obj] if isinstance(obj, Plot) else list(obj.select({"type": Plot}))
    for plot in plots:
        plot.sizing_mode = "fixed"
        if width is not None:
            plot.width = int(width)
        if height is not None:
            plot.height = int(height)
        plot.toolbar_location = None
    if not isinstance(obj, Plot):
        for model in [obj, *obj.select({"type": type(obj)})]:
            if hasattr(model, "sizing_mode"):
                model.sizing_mode = None
        if hasattr(obj, "toolbar_location"):
            obj.toolbar_location = None


class Exporter:
    """PNG export with one browser for many figures; a context manager."""

    def __init__(
        self,
        scale: float = 1.0,
        chromium: str | None = None,
        chromedriver: str | None = None,
    ):
        if not scale > 0:
            raise ValueError(f"`scale` must be positive, got {scale!r}")
        self.scale = float(scale)
        self.chromium = chromium or os.environ.get(ENV_CHROMIUM) or CHROMIUM
        self.chromedriver = (
            chromedriver or os.environ.get(ENV_CHROMEDRIVER) or CHROMEDRIVER
        )
        self._driver = None
        self._lock = threading.Lock()

    def __enter__(self) -> Exporter:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def check(self) -> None:
        """BrowserMissing now rather than at the first PNG."""
        check_browser(self.chromium, self.chromedriver)

    def _get_driver(self):
        if self._driver is None:
            self._driver = make_driver(self.chromium, self.chromedriver, self.scale)
        return self._driver

    def png(self, obj, path, width=None, height=None) -> tuple[int, int]:
        """Write `obj` (a figure, or a layout of figures) as a PNG; returns its
        pixel size. width/height [CSS px] set every plot's size (None: keep)."""
        from bokeh.io import export_png

        _fix_size(obj, width, height)
        with self._lock:
            driver = self._get_driver()
            try:
                export_png(
                    obj,
                    filename=os.fspath(path),
                    webdriver=driver,
                    timeout=EXPORT_TIMEOUT_S,
                    scale_factor=self.scale,
                )
            except Exception as exc:  # selenium or bokeh: one line for the caller
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                raise ExportError(
                    f"cannot export {os.fspath(path)!r}: {type(exc).__name__}: {first}"
                ) from None
        return png_size(path)

    def close(self) -> None:
        with self._lock:
            if self._driver is not None:
                try:
                    self._driver.quit()
                finally:
                    self._driver = None


def png_size(path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's header."""
    with open(path, "rb") as fh:
        head = fh.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise ExportError(f"{os.fspath(path)!r} is not a PNG file")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def ensure_dir(path) -> Path:
    """The output directory, created if missing (OSError if impossible)."""
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p


# ------------------------------------------------------------------ jobs


@dataclass
class Written:
    """What one figure's export wrote: files, PNG pixel size, warnings."""

    name: str
    files: list[str] = field(default_factory=list)
    png_size: tuple[int, int] | None = None
    warnings: list[str] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)  # of the runs behind it

    @property
    def not_ok(self) -> int:
        """Runs behind the output that did not finish 'ok'."""
        return sum(1 for st in self.statuses if st != "ok")

    elapsed_s: float = 0.0


def export_paper_figure(
    number: int,
    out: Path,
    resolution: str,
    service,
    exporter: Exporter | None,
    width: int,
    height: int,
    progress=None,
    on_result=None,
    sweeps: dict | None = None,
    executor="serial",
    refine: int = 0,
) -> Written:
    """figNN.png (unless exporter is None), figNN.csv, figNN.json (the facts,
    runs and caption) and, for Figs. 10-15, figNN.nc (the sweep). refine: see
    `app.figures.paper.paper_figure`."""
    from app.figures.paper import paper_figure
    from cache.sweep import sweep_to_file

    t0 = time.perf_counter()
    fig = paper_figure(
        number,
        resolution,
        service,
        progress=progress,
        on_result=on_result,
        sweeps=sweeps,
        executor=executor,
        refine=refine,
    )
    done = Written(fig.name, warnings=list(fig.warnings))
    done.statuses = [r["status"] for r in fig.runs if r["checked"]]
    base = Path(out) / fig.name
    if exporter is not None:
        done.png_size = exporter.png(fig.layout(width, height), f"{base}.png")
        done.files.append(f"{base}.png")
    write_table(f"{base}.csv", fig.table())
    done.files.append(f"{base}.csv")
    if fig.sweep is not None:
        sweep_to_file(fig.sweep, f"{base}.nc")
        done.files.append(f"{base}.nc")
    write_json(
        f"{base}.json",
        {
            "figure": number,
            "caption": fig.caption,
            "resolution": resolution,
            "facts": fig.facts,
            "runs": fig.runs,
            "warnings": fig.warnings,
        },
    )
    done.files.append(f"{base}.json")
    done.elapsed_s = time.perf_counter() - t0
    return done


def _case_figures(sprung: bool = False, rail: bool = False) -> tuple[str, ...]:
    """The dashboard's figures of one run that a case export draws (app.figures.run;
    not the deflection animation, whose frames a static export does not fill, the
    sprung masses' accelerations only for a sprung vehicle and the rail top only
    where it is not straight)."""
    from app.figures.run import FIGURES

    skip = {"fig_deflection"} | (set() if sprung else {"fig_vehicle"})
    skip |= set() if rail else {"fig_rail"}
    return tuple(name for name in FIGURES if name not in skip)


# wheel positions of the field snapshots, relative to the transition centre [m]
CASE_FIELD_OFFSETS = (-5.0, 0.0, 2.0, 5.0)


def case_field_figure(x, t, W, v, width=560, height=320, wheel="wheel"):
    """`fig_field`: w(x, t) [mm] at the snapshot times, one line per time (its
    legend gives where the `wheel`, a bogie's or a car's leading one, is)."""
    from bokeh.plotting import figure

    fig = figure(
        name="fig_field",
        title="Beam displacement w(x, t), positive upward",
        width=width,
        height=height,
        x_axis_label="x [m]",
        y_axis_label="w [mm]",
        toolbar_location=None,
    )
    from app.figures.sweeps import LINE_COLORS, LINE_DASHES

    for i, ti in enumerate(t):
        fig.line(
            x,
            1e3 * W[i],
            line_color=LINE_COLORS[i % len(LINE_COLORS)],
            line_dash=LINE_DASHES[i % len(LINE_DASHES)],
            line_width=1.6,
            legend_label=f"t = {ti:.4f} s ({wheel} at {v * ti:.2f} m)",
        )
    fig.legend.location = "bottom_right"
    fig.legend.label_text_font_size = "9pt"
    return fig


def export_case(
    case,
    out: Path,
    service,
    exporter: Exporter | None,
    width: int,
    height: int,
    progress=None,
    refine: int = 0,
) -> Written:
    """case.csv (the histories, exactly as `transzone solve` writes them),
    case.json (the summary), case_spectrum.csv, case_field.csv and the PNGs of
    the dashboard's figures (force, displacement, velocity, power, spectrum,
    stiffness) and of the field snapshots."""
    from dataclasses import asdict

    from app.figures.run import build_figures
    from app.outputs import write_csv

    t0 = time.perf_counter()
    result = service.solve(case, progress=progress, refine=refine)
    s = result.summary
    done = Written("case")
    done.statuses = [result.status]
    if result.status != "ok":
        done.warnings.append(
            f"the run finished with status {result.status!r}: {result.message}"
        )
    base = Path(out)
    write_csv(base / "case.csv", result.columns())
    document = dict(s)
    document["inputs"] = {
        part: asdict(getattr(case, part))
        for part in ("track", "transition", "vehicle", "numerics")
    }
    if not case.rail.straight:
        document["inputs"]["rail"] = asdict(case.rail)
    write_json(base / "case.json", document)
    f, amp = result.power_spectrum()
    write_table(base / "case_spectrum.csv", {"f": f, "amp": amp})
    length, v = float(s["length"]), float(s["v"])
    # the leading wheel at the snapshots' offsets from the transition centre
    xs = np.clip(float(s["x_tc"]) + np.asarray(CASE_FIELD_OFFSETS), 0.0, length)
    x, t_used, W = result.field(np.unique(xs) / v)
    cols = {"x": x}
    cols.update({f"w_t={ti:.6f}": W[i] for i, ti in enumerate(t_used)})
    write_table(base / "case_field.csv", cols)
    done.files += [
        str(base / n)
        for n in ("case.csv", "case.json", "case_spectrum.csv", "case_field.csv")
    ]
    if exporter is not None:
        figs = build_figures(
            result, case, sizing_mode="fixed", width=width, height=height
        )
        names = _case_figures(bool(result.sprung), result.r is not None)
        figs = {name: figs[name] for name in names}
        wheel = "leading wheel" if result.wheels else "wheel"
        figs["fig_field"] = case_field_figure(x, t_used, W, v, width, height, wheel)
        for name, fig in figs.items():
            path = base / f"case_{name[4:]}.png"
            size = exporter.png(fig, path, width, height)
            done.png_size = done.png_size or size
            done.files.append(str(path))
    done.elapsed_s = time.perf_counter() - t0
    return done


def _combos(ds, keep):
    """Every combination of the values of the dims not in `keep` (as dicts)."""
    import itertools

    other = [d for d in ds.dims if d not in keep]
    values = [list(ds[d].values) for d in other]
    return [
        dict(zip(other, combo, strict=True)) for combo in itertools.product(*values)
    ]


def _title(combo: Mapping) -> dict:
    """{'title': 'v = 0.50 c_ph,min, ...'} for a panel of further axes, else {}."""
    from app.quantities import legend_label

    if not combo:
        return {}
    return {"title": ", ".join(legend_label(k, v) for k, v in combo.items())}


def export_sweep(
    path,
    out: Path,
    exporter: Exporter | None,
    width: int,
    height: int,
    metrics=None,
    x=None,
    y=None,
) -> list[Written]:
    """For a saved sweep: <stem>.csv and <stem>.nc (the cells), and per metric
    <stem>_<metric>_heatmap.png (two or more axes) and <stem>_<metric>_lines.png
    (the metric against x, one line per y value; one panel per value of any
    further axis)."""
    from bokeh.layouts import gridplot

    from app.figures.sweeps import build_heatmap, build_lines
    from cache.sweep import METRICS, load_sweep, sweep_to_file

    t0 = time.perf_counter()
    ds = load_sweep(path)
    dims = list(ds.dims)
    if len(dims) == 1:
        ds = ds.expand_dims({"sweep": ["sweep"]})
        dims = list(ds.dims)
    available = [m for m in ds.data_vars if m in METRICS]
    metrics = list(metrics or available)
    for m in metrics:
        if m not in available:
            raise ValueError(
                f"metric {m!r} is not in {os.fspath(path)!r} (it has "
                f"{', '.join(available) or 'none'})"
            )
    x = dims[-1] if x is None else x
    y = [d for d in dims if d != x][-1] if y is None else y
    for name, flag in ((x, "--x"), (y, "--y")):
        if name not in dims:
            raise ValueError(f"{flag} {name!r}: the sweep's axes are {', '.join(dims)}")
    numeric = [d for d in (x, y) if ds[d].dtype.kind in "fiu"]
    stem = Path(out) / Path(path).stem
    done = Written(stem.name)
    sweep_to_file(ds, f"{stem}.csv")
    sweep_to_file(ds, f"{stem}.nc")
    done.files += [f"{stem}.csv", f"{stem}.nc"]
    statuses = [str(s) for s in ds["status"].values.ravel()]
    done.statuses = statuses
    if done.not_ok:
        done.warnings.append(f"{done.not_ok} of {len(statuses)} cells are not 'ok'")
    results = [done]
    if exporter is None:
        return results
    for m in metrics:
        figs = {}
        if len(numeric) == 2:
            figs["heatmap"] = [
                build_heatmap(ds, m, x=x, y=y, select=c, **_title(c))
                for c in _combos(ds, (x, y))
            ]
        if x in numeric:
            figs["lines"] = [
                build_lines(ds, m, x=x, line=y, select=c, **_title(c))
                for c in _combos(ds, (x, y))
            ]
        for kind, panels in figs.items():
            t1 = time.perf_counter()
            target = f"{stem}_{m}_{kind}.png"
            grid = gridplot(panels, ncols=min(2, len(panels)), toolbar_location=None)
            item = Written(Path(target).stem, files=[target])
            item.png_size = exporter.png(grid, target, width, height)
            item.elapsed_s = time.perf_counter() - t1
            results.append(item)
    done.elapsed_s = time.perf_counter() - t0
    return results


__all__ = [
    "BrowserMissing",
    "Written",
    "export_case",
    "export_paper_figure",
    "export_sweep",
    "CHROMEDRIVER",
    "CHROMIUM",
    "ExportError",
    "Exporter",
    "check_browser",
    "ensure_dir",
    "make_driver",
    "png_size",
]
