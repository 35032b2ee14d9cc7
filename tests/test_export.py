"""Headless figure export (`transzone export`, app.export, app.figures.paper,
app.figures.sweeps) at draft resolution.

Stored values: tests/data/paper_figures_draft.json holds, for every reproduced
figure at draft resolution, the facts it reports (maximum contact force,
loss-of-contact events, errors against the benchmark, sweep curves) and a
summary of each drawn curve (length, min, max, mean, eleven samples). The run is
deterministic; the comparison allows 1e-5 relative (1e-9 absolute) for BLAS and
thread round-off. Regenerate them after an intended change of the numerics with

    python3 tests/test_export.py --regenerate

PNG checks need Debian's chromium and chromium-driver (as the dashboard's browser
tests do).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import CHROMEDRIVER, CHROMIUM, HAVE_BROWSER

DATA = Path(__file__).parent / "data" / "paper_figures_draft.json"
RTOL, ATOL = 1e-5, 1e-9
# Values of a run that is unresolved on purpose: Fig. 3b's M = 7.5 kg puts the
# contact resonance near f_max, so its error e^B (a ratio to a w that passes near
# zero) follows the floating-point rounding: 1e-4 between two CPUs, 13 % between
# numpy 2.0 and 2.4 (seen). Its digits are not compared, only its status (in
# "statuses") and the trend (test_paper_behaviour_visible_at_draft_resolution).
LOOSE = {"/facts/error_B/7.5/": math.inf, "/curves/b/M = 7.5 kg/": math.inf}
SAMPLES = 11
needs_browser = pytest.mark.skipif(
    not HAVE_BROWSER,
    reason=f"needs Debian's chromium and chromium-driver ({CHROMIUM}, {CHROMEDRIVER})",
)


def _summary(y) -> dict:
    y = np.asarray(y, dtype=float)
    idx = np.linspace(0, y.size - 1, SAMPLES).astype(int)
    return {
        "n": int(y.size),
        "min": float(np.nanmin(y)),
        "max": float(np.nanmax(y)),
        "mean": float(np.nanmean(y)),
        "samples": [float(v) for v in y[idx]],
    }


def reference_values(fig) -> dict:
    """What is stored for a figure: its facts and a summary of each curve."""
    out = {"facts": json.loads(json.dumps(fig.facts, default=float))}
    out["curves"] = {
        f"{p.key}/{c.label}": _summary(c.y)
        for p in fig.panels
        for c in p.curves
        if c.kind == "line"
    }
    out["statuses"] = [r["status"] for r in fig.runs]
    return out


def _compare(got, want, path="") -> list[str]:
    """Differences between two JSON-like values (floats with RTOL/ATOL)."""
    if isinstance(want, dict):
        if not isinstance(got, dict) or set(got) != set(want):
            return [f"{path}: keys {sorted(got)} != {sorted(want)}"]
        return [d for k in want for d in _compare(got[k], want[k], f"{path}/{k}")]
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{path}: {got!r} != {want!r}"]
        return [
            d
            for i, (g, w) in enumerate(zip(got, want, strict=True))
            for d in _compare(g, w, f"{path}[{i}]")
        ]
    if isinstance(want, float) or isinstance(got, float):
        if want is None or got is None:
            return [] if got is want else [f"{path}: {got!r} != {want!r}"]
        g, w = float(got), float(want)
        if math.isnan(w) and math.isnan(g):
            return []
        rtol = max([RTOL] + [t for key, t in LOOSE.items() if path.startswith(key)])
        if math.isclose(g, w, rel_tol=rtol, abs_tol=ATOL):
            return []
        return [f"{path}: {g!r} != stored {w!r}"]
    return [] if got == want else [f"{path}: {got!r} != stored {want!r}"]


def _nan_to_none(obj):
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_nan_to_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _draft_figures(service):
    from app.figures.paper import FIGURES, paper_figure

    sweeps: dict = {}
    return {n: paper_figure(n, "draft", service, sweeps=sweeps) for n in FIGURES}


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    from cache.service import SolverService

    # the session's cache (conftest points TRANSZONE_CACHE_DIR there too)
    return SolverService(directory=tmp_path_factory.getbasetemp() / "cache")


@pytest.fixture(scope="module")
def draft(service):
    return _draft_figures(service)


def _png_pixels(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def assert_not_blank(path):
    px = _png_pixels(path)
    colours = np.unique(px.reshape(-1, 3), axis=0)
    assert len(colours) > 10, f"{path}: {len(colours)} colours"
    assert px.astype(float).var() > 100.0, f"{path}: pixel variance too small"
    # something dark (lines, text) on the light background
    assert (px.sum(axis=2) < 200).mean() > 1e-3, f"{path}: no dark pixels"


# ------------------------------------------------------------------ data


def test_stored_values_cover_every_reproduced_figure():
    from app.figures.paper import FIGURES, NOT_REPRODUCED

    stored = json.loads(DATA.read_text())
    assert sorted(int(k) for k in stored) == list(FIGURES)
    assert not NOT_REPRODUCED  # Fig. 5's question is answered with the presets


@pytest.mark.parametrize("number", [2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15])
def test_figure_data_matches_stored_values(draft, number):
    stored = json.loads(DATA.read_text())[str(number)]
    got = _nan_to_none(json.loads(json.dumps(reference_values(draft[number]))))
    diffs = _compare(got, stored)
    assert not diffs, "\n".join(diffs[:10])


def test_fig5_one_mass_curves_are_the_fig10_sweep(draft):
    """Fig. 5's one-mass curves are cases that the l_t sweep behind Fig. 10 also
    runs (solved here one by one, there as a sweep): equal to 1e-12; and the
    presets' heavier wheel (the coach's 1500 kg) raises Q_max above the paper's
    750 kg wheel at every l_t and speed soft-to-stiff."""
    ds = draft[10].sweep
    facts = draft[5].facts
    for direction in ("soft-to-stiff", "stiff-to-soft"):
        for v in (0.5, 0.95):
            curve = facts[direction][f"one-mass, v = {v:g} c_ph,min"]
            for lt, q in curve.items():
                cell = ds["q_max_ratio"].sel(
                    direction=direction, v_ratio=v, lt=float(lt)
                )
                assert q == pytest.approx(float(cell), rel=1e-12), (direction, v, lt)
    for v in (0.5, 0.95):
        one = facts["soft-to-stiff"][f"one-mass, v = {v:g} c_ph,min"]
        coach = facts["soft-to-stiff"][f"coach, v = {v:g} c_ph,min"]
        assert all(coach[lt] > one[lt] for lt in one)


def test_fig5_car_is_its_leading_bogie_and_a_little_more(draft):
    """Fig. 5's whole car (`coach-car`): its bogies run 19.9 m apart, so its
    Q_max/Q0 is nearly the lone bogie's (`coach-bogie`, the same bogie and
    half the body: the two bogies decouple as they move apart, test_bogie.py),
    within 1.5 % at every l_t, speed and direction (measured -0.09 % to
    +0.95 %, the most at 0.95 c_ph,min soft-to-stiff, where the trailing
    bogie meets the leading one's wake on the rail)."""
    facts = draft[5].facts
    for direction, curves in facts.items():
        for v in (0.5, 0.95):
            car = curves[f"coach-car, v = {v:g} c_ph,min"]
            bogie = curves[f"coach-bogie, v = {v:g} c_ph,min"]
            for lt, q in car.items():
                assert abs(q / bogie[lt] - 1) <= 0.015, (direction, v, lt)


def test_paper_behaviour_visible_at_draft_resolution(draft):
    """Independent of the stored values: what the paper reports is there already
    at draft resolution (Fig. 6 / 8: soft-to-stiff Q_max well above stiff-to-
    soft, loss of contact only soft-to-stiff; Fig. 3: error decreases in f_max;
    Fig. 10: Q_max falls with l_t soft-to-stiff)."""
    f6, f8 = draft[6].facts, draft[8].facts
    assert f6["soft-to-stiff"]["q_max_ratio"] > 2.0 * 1.0
    assert f6["stiff-to-soft"]["q_max_ratio"] < 1.4
    assert f8["soft-to-stiff"]["contact_loss_events"] >= 1
    assert f8["stiff-to-soft"]["contact_loss_events"] == 0
    err = draft[3].facts["error_A"]
    assert err["2000"]["max_after_start_pct"] < err["1000"]["max_after_start_pct"]
    curves = draft[10].facts["curves"]["soft-to-stiff"]
    for curve in curves.values():
        y = np.asarray(curve["y"], dtype=float)
        assert np.all(np.diff(y) < 0)


def test_figure_table_holds_every_curve(draft):
    fig = draft[6]
    table = fig.table()
    n = sum(len(c.x) for p in fig.panels for c in p.curves)
    assert len(table["x"]) == len(table["y"]) == len(table["panel"]) == n
    # the contact force of panel (c) is the run's Q / Q0
    sel = np.array(table["panel"]) == "c"
    r_curve = next(c for c in fig.panels[2].curves)
    assert np.array_equal(np.asarray(table["y"])[sel], r_curve.y)


def test_unknown_figures_are_refused(service):
    from app.figures.paper import paper_figure

    for number in (1, 16):
        with pytest.raises(ValueError, match="the reproduced figures are 2, 3, 4, 5"):
            paper_figure(number, "draft", service)


# ------------------------------------------------------------------ sweep figures


def test_heatmap_source_is_filled_cell_by_cell_from_streamed_rows():
    from app.figures.sweeps import heatmap_figure, heatmap_patch, heatmap_source

    axes = {"v_ratio": [0.5, 0.9], "lt": [0.1, 1.0, 5.0]}
    src = heatmap_source(axes, "contact_loss_duration")
    assert src.name == "src_sweep_heatmap"
    assert list(src.data["status"]) == ["pending"] * 6
    # cells tile the uneven axis: edges half-way between the values
    assert np.allclose(src.data["width"][:3], [0.9, 2.45, 4.0])
    assert np.allclose(src.data["xc"][:3], [0.1, 1.775, 5.0])
    row = {"contact_loss_duration": 2.5e-4, "status": "ok", "message": ""}
    src.patch(heatmap_patch(src, (1, 2), row))  # v 0.9, lt 5
    assert src.data["value"][5] == pytest.approx(0.25)  # ms
    assert src.data["status"][5] == "ok" and np.isnan(src.data["value"][0])
    fig = heatmap_figure(src)
    assert fig.name == "fig_sweep_heatmap"
    assert fig.xaxis[0].axis_label == "transition length l_t [m]"
    assert "[ms]" in fig.right[0].title


def test_lines_and_maxima_follow_the_dataset(draft):
    from app.figures.sweeps import build_lines, lines_data, maxima_data

    ds = draft[12].sweep
    sel = ds.sel(direction="soft-to-stiff")
    data = lines_data(
        ds, "q_max_ratio", "v_ratio", "lt", {"direction": "soft-to-stiff"}
    )
    assert data["label"] == ["l_t = 0.1 m", "l_t = 6 m"]
    assert np.array_equal(data["ys"][0], sel["q_max_ratio"].sel(lt=0.1).values)
    peaks = maxima_data(data)
    assert peaks["y"][0] == pytest.approx(float(sel["q_max_ratio"].sel(lt=0.1).max()))
    fig = build_lines(
        ds, "q_max_ratio", "v_ratio", "lt", {"direction": "stiff-to-soft"}
    )
    assert fig.name == "fig_sweep_lines"
    with pytest.raises(ValueError, match="direction"):
        lines_data(ds, "q_max_ratio", "v_ratio", "lt")


# ------------------------------------------------------------------ PNG, CLI


def test_missing_chromium_or_driver_is_one_line_naming_the_package(
    tmp_path, monkeypatch, capsys
):
    """Whatever this machine has installed: each missing piece is named."""
    from app import cli
    from app.cli import exits

    present = tmp_path / "present"  # an executable stand-in, never started
    present.write_text("#!/bin/sh\nexit 1\n")
    present.chmod(0o755)
    missing = str(tmp_path / "missing")
    for chromium, driver, packages in (
        (missing, str(present), ["`chromium`"]),
        (str(present), missing, ["`chromium-driver`"]),
        (missing, missing, ["`chromium`", "`chromium-driver`"]),
    ):
        monkeypatch.setenv("TRANSZONE_CHROMIUM", chromium)
        monkeypatch.setenv("TRANSZONE_CHROMEDRIVER", driver)
        code = cli.main(["export", "--figure", "2", "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == exits.EXIT_BROWSER
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1, err
        for package in packages:
            assert package in lines[0], err
        other = {"`chromium`", "`chromium-driver`"} - set(packages)
        assert not any(f"package {o}" in lines[0] for o in other), err
        assert "Traceback" not in err
        assert not (tmp_path / "o" / "fig02.png").exists()


@needs_browser
def test_png_pixel_size_scale_and_not_blank(draft, tmp_path):
    from app.export import Exporter, png_size

    with Exporter(scale=1) as ex:
        size = ex.png(draft[6].layout(300, 200), tmp_path / "a.png")
        single = ex.png(draft[2].layout(300, 200), tmp_path / "b.png")
    assert size == (600, 400) == png_size(tmp_path / "a.png")  # 2 x 2 panels
    assert single == (300, 200)
    with Exporter(scale=2) as ex:
        assert ex.png(draft[10].layout(300, 200), tmp_path / "c.png") == (1200, 400)
    for name in ("a", "b", "c"):
        assert_not_blank(tmp_path / f"{name}.png")


@needs_browser
def test_cli_exports_paper_figures_with_their_data(draft, service, tmp_path, capsys):
    from app import cli
    from app.cli import exits
    from cache.sweep import load_sweep

    out = tmp_path / "figs"
    args = ["export", "--figure", "2", "--figure", "14", "--resolution", "draft"]
    args += ["--out", str(out), "--width", "320", "--height", "240"]
    args += ["--cache-dir", str(service.directory)]
    code = cli.main(args)
    printed = capsys.readouterr()
    # a draft's p = 10 cell is 'unresolved': it is refined once by default (to dx
    # 0.05 m, 4 kHz, where it still rings next to f_max: exit 3 with a warning)
    assert code in (exits.EXIT_OK, exits.EXIT_NOT_OK), printed.err
    for name in ("fig02.png", "fig02.csv", "fig02.json", "fig14.png", "fig14.nc"):
        assert (out / name).is_file(), name
    assert "fig14 png=640x240px" in printed.out
    assert_not_blank(out / "fig14.png")
    # the NetCDF and the CSV are the sweep behind the figure: the API's draft
    # sweep, but for its unresolved cells, which are the refined runs
    ds = load_sweep(out / "fig14.nc")
    want = draft[14].sweep
    flagged = want["status"].values == "unresolved"
    assert flagged.any()
    assert np.array_equal(ds["refinements"].values > 0, flagged)
    assert (ds["status"].values[~flagged] == "ok").all()
    # the refined cell is the case at the finer resolution
    idx = tuple(np.argwhere(flagged)[0])
    from app.figures.paper import SWEEP_FIGURES, SWEEPS, sweep_axes, sweep_base
    from cache.sweep import cells, normalize_axes

    spec = SWEEPS[SWEEP_FIGURES[14][0]]
    grid = cells(sweep_base(spec, "draft"), normalize_axes(sweep_axes(spec, "draft")))
    case = next(c for i, _, c in grid if tuple(i) == idx)
    finer = service.solve(case.replace(dx=0.05, f_max=4000.0))
    assert ds["q_max_ratio"].values[idx] == finer.summary["q_max_ratio"]
    assert (code == exits.EXIT_OK) == (finer.status == "ok")
    same = ~flagged
    assert np.allclose(ds["q_max_ratio"].values[same], want["q_max_ratio"].values[same])
    meta = json.loads((out / "fig14.json").read_text())
    assert meta["resolution"] == "draft" and meta["facts"]["metric"] == "q_max_ratio"
    assert sum(r.get("refinements", 0) for r in meta["runs"]) == flagged.sum()
    # --refine 0: the draft as asked, and exit 3 naming the unresolved cells
    code = cli.main([*args, "--refine", "0", "--no-png"])
    printed = capsys.readouterr()
    assert code == exits.EXIT_NOT_OK and "did not finish 'ok'" in printed.err
    ds = load_sweep(out / "fig14.nc")
    assert np.allclose(ds["q_max_ratio"].values, want["q_max_ratio"].values)
    assert cli.main(args[:1] + ["--figure", "16", "--out", str(out)]) == 2
    assert "--figure 16" in capsys.readouterr().err


@needs_browser
def test_case_csv_equals_what_the_service_returns(service, tmp_path, capsys):
    from app import cli
    from app.cli import exits
    from app.outputs import CSV_COLUMNS
    from cache.service import Case
    from solver.params import Numerics, Track, Transition, Vehicle

    flags = ["--p", "5", "--x-tc", "8", "--v-ratio", "0.8", "--dx", "0.1"]
    flags += ["--f-max", "2000"]
    out = tmp_path / "case"
    code = cli.main(
        ["export", "--case", *flags, "--out", str(out), "--width", "300"]
        + ["--height", "200", "--scale", "1", "--cache-dir", str(service.directory)]
    )
    printed = capsys.readouterr()
    assert code in (exits.EXIT_OK, exits.EXIT_NOT_OK), printed.err
    case = Case(
        Track(),
        Transition(p=5.0, lt=0.1, x_tc=8.0),
        Vehicle(v_ratio=0.8),
        Numerics(dx=0.1, f_max=2000.0),
    )
    res = service.solve(case)
    header = (out / "case.csv").read_text().splitlines()[0].split(",")
    assert header == list(CSV_COLUMNS)
    data = np.loadtxt(out / "case.csv", delimiter=",", skiprows=1)
    cols = res.columns()
    for j, name in enumerate(header):
        assert np.allclose(data[:, j], cols[name], rtol=1e-9, atol=0, equal_nan=True)
    summary = json.loads((out / "case.json").read_text())
    assert summary["q_max_ratio"] == pytest.approx(res.summary["q_max_ratio"])
    spec = np.loadtxt(out / "case_spectrum.csv", delimiter=",", skiprows=1)
    f, amp = res.power_spectrum()
    assert np.allclose(spec[:, 0], f) and np.allclose(spec[:, 1], amp, rtol=1e-8)
    for name in ("force", "displacement", "power", "spectrum", "stiffness", "field"):
        png = out / f"case_{name}.png"
        assert _png_pixels(png).shape == (200, 300, 3), name
        assert_not_blank(png)


@needs_browser
def test_cli_exports_a_saved_sweep(draft, tmp_path, capsys):
    from app import cli
    from app.cli import exits
    from cache.sweep import sweep_table, sweep_to_file

    ds = draft[10].sweep.sel(direction="soft-to-stiff")
    path = tmp_path / "lt.nc"
    sweep_to_file(ds, path)
    out = tmp_path / "out"
    code = cli.main(
        ["export", "--sweep", str(path), "--metric", "q_max_ratio", "--out", str(out)]
        + ["--width", "300", "--height", "220"]
    )
    printed = capsys.readouterr()
    assert code in (exits.EXIT_OK, exits.EXIT_NOT_OK), printed.err
    for kind in ("heatmap", "lines"):
        png = out / f"lt_q_max_ratio_{kind}.png"
        assert _png_pixels(png).shape == (220, 300, 3)
        assert_not_blank(png)
    import pandas as pd

    table = pd.read_csv(out / "lt.csv")
    want = sweep_table(ds)
    assert np.allclose(table["q_max_ratio"], want["q_max_ratio"], equal_nan=True)
    code = cli.main(
        ["export", "--sweep", str(path), "--metric", "nope", "--out", str(out)]
    )
    assert code == exits.EXIT_INVALID and "nope" in capsys.readouterr().err


# ------------------------------------------------------------------ regenerate


def regenerate(path: Path = DATA) -> None:
    import tempfile

    from cache.service import SolverService

    with tempfile.TemporaryDirectory() as tmp:
        figs = _draft_figures(SolverService(directory=tmp))
    stored = {str(n): _nan_to_none(reference_values(f)) for n, f in figs.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(stored, indent=1, default=float) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    if sys.argv[1:] == ["--regenerate"]:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        regenerate()
    else:
        sys.exit("usage: python3 tests/test_export.py --regenerate")
