"""The dashboard without a browser: the case model, its URL form, presets, the
figure builders and the session logic (worker thread, newest request wins)."""

import gc
import io
import json
import math
import shutil
import subprocess
import threading
import time
import urllib.parse
import weakref
from dataclasses import replace

import numpy as np
import pytest
from bokeh.document import Document
from bokeh.models import ColumnDataSource, HoverTool

from app.figures import run as figures
from app.web import dashboard, state
from app.web.dashboard import STAGE_SPAN, Dashboard, derived_quantities
from app.web.dashboard import key_figures_markdown
from app.web.server import add_arguments, websocket_origins
from app.web.session_thread import SessionThread
from app.web.state import CaseControls, error_field, from_query, to_query
from app.web.streaming import ChunkBuffer
from cache.service import Case, SolverService
from solver.dispersion import c_ph_min, cutoff_frequency
from solver.params import Numerics, ParameterError, Track, Transition, Vehicle

PAPER = Numerics(dx=0.05, f_max=8000.0)  # the dashboard's default
# a short domain at the draft resolution: a ~0.1 s solve
SMALL = {"x_tc": 8.0, "length": 20.0, "dx": 0.1, "f_max": 2000.0}


def small_case(**changes) -> Case:
    values = {**state.defaults(), **SMALL, **changes}
    return CaseControls(**values).to_case()


@pytest.fixture(scope="module")
def fig8_result(tmp_path_factory):
    """Fig. 8's soft-to-stiff physics (p 10) on a short domain at the draft
    resolution (~1 s): two loss-of-contact events."""
    values = {**state.preset_values("fig8-soft-to-stiff"), **SMALL, "length": 18.0}
    case = CaseControls(**values).to_case()
    service = SolverService(directory=tmp_path_factory.mktemp("fig8-cache"))
    return case, service.solve(case)


# ----------------------------------------------------------------- the model


def test_slider_bounds_are_the_issue_ranges():
    p = CaseControls.param
    assert p.p.bounds == (1.0, 20.0)
    assert p.v_ratio.bounds == (0.1, 1.2)
    assert p.lt.bounds == (0.0, 10.0)  # 0: the abrupt jump of Fig. 4
    assert p.M.bounds == (100.0, 2000.0)
    assert p.direction.objects == ["soft-to-stiff", "stiff-to-soft"]
    c = CaseControls()
    for name, bad in (("p", 20.5), ("v_ratio", 0.05), ("lt", -0.1), ("M", 50.0)):
        with pytest.raises(ValueError, match=name):
            setattr(c, name, bad)
    for name in CaseControls.param:
        if name != "name":
            assert CaseControls.param[name].doc, f"{name} has no doc"


def test_defaults_are_table_1_at_the_papers_resolution():
    expected = Case(
        Track(),
        Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0),
        Vehicle(v_ratio=0.9, M=750.0, Q0=80e3, C_H=1.1864e11),
        Numerics(dx=0.05, f_max=8000.0),
    )
    assert CaseControls().to_case() == expected
    # the advanced defaults are the solver's own Table 1 defaults
    c = CaseControls()
    for name, (part, field) in state.CASE_FIELDS.items():
        if part in ("track", "vehicle"):
            assert getattr(c, name) == getattr(expected, part).__dict__[field]


def test_to_case_converts_every_field():
    c = CaseControls(
        p=7,  # a whole-number slider value arrives as int
        v_ratio=0.5,
        lt=2.5,
        M=500,
        direction="stiff-to-soft",
        EI=5e6,
        rho=300.0,
        k_soft=1e8,
        zeta=0.1,
        Q0=1e5,
        C_H=1e11,
        f_max=4000.0,
        dx=0.05,
        x_tc=None,
        length=60.0,
    )
    case = c.to_case()
    assert case == Case(
        Track(EI=5e6, rho=300.0, k_soft=1e8, zeta=0.1),
        Transition(p=7.0, lt=2.5, direction="stiff-to-soft", x_tc=None),
        Vehicle(v_ratio=0.5, M=500.0, Q0=1e5, C_H=1e11),
        Numerics(dx=0.05, f_max=4000.0, length=60.0),
    )
    assert isinstance(case.transition.p, float) and isinstance(case.vehicle.M, float)


@pytest.mark.parametrize(
    "name, value, build",
    [
        ("zeta", 0.99, lambda: Track(zeta=0.99)),
        ("EI", -1.0, lambda: Track(EI=-1.0)),
        ("dx", 2.0, lambda: Numerics(dx=2.0)),
        ("f_max", 50.0, lambda: Numerics(f_max=50.0)),
        ("x_tc", 0.01, lambda: Transition(lt=0.1, x_tc=0.01)),
    ],
)
def test_invalid_advanced_value_gives_the_solvers_message(name, value, build):
    with pytest.raises(ParameterError) as expected:
        build()
    c = CaseControls()
    setattr(c, name, value)  # the advanced parameters have no bounds of their own
    with pytest.raises(ParameterError):
        c.to_case()
    assert c.validate() is None
    assert c.error == str(expected.value)
    assert error_field(c.error) == name
    setattr(c, name, CaseControls.param[name].default)
    assert c.validate() == CaseControls().to_case() and c.error == ""


def test_reset_restores_the_defaults():
    c = CaseControls(p=12.0, M=1500.0, zeta=0.4, x_tc=None, length=40.0)
    c.reset()
    assert c.values() == state.defaults()


# ------------------------------------------------------------------ the URL


URL_CASES = [
    state.defaults(),
    {**state.defaults(), "p": 7.5, "x_tc": None, "length": 62.5, "M": 1000},
    state.preset_values("fig4-validation"),
    state.preset_values("fig8-stiff-to-soft"),
]


@pytest.mark.parametrize("values", URL_CASES)
def test_url_round_trip(values):
    query = to_query(values)
    assert all(isinstance(v, str) for v in query.values())
    assert from_query(query) == values
    # through a real query string, parsed the way Panel parses the browser's URL
    from panel.util import parse_query

    search = "?" + urllib.parse.urlencode(query)
    assert from_query(parse_query(search)) == values
    c = CaseControls(**from_query(parse_query(search)))
    assert c.values() == values


def test_url_auto_and_bad_values():
    assert to_query({"x_tc": None, "length": None}) == {
        "x_tc": "auto",
        "length": "auto",
    }
    assert from_query({"x_tc": "auto", "length": "null", "unknown": "1"}) == {
        "x_tc": None,
        "length": None,
    }
    assert from_query({"p": "7.5", "direction": "stiff-to-soft"}) == {
        "p": 7.5,
        "direction": "stiff-to-soft",
    }
    with pytest.raises(ValueError, match="'p'"):
        from_query({"p": "abc"})
    with pytest.raises(ValueError, match="'M'"):
        from_query({"M": "nan"})
    with pytest.raises(ValueError, match="p"):  # out of the slider's bounds
        CaseControls(**from_query({"p": "50"}))


def test_location_sync_loads_exactly_the_linked_case():
    """state.sync_location (what the served app does) on Panel's own Location:
    a shared link loads its case, 'auto' included, on every admitted Panel."""
    from panel.io.location import Location

    loc = Location(search="?p=7.5&x_tc=auto&direction=stiff-to-soft&length=auto")
    c = CaseControls()
    assert state.sync_location(c, loc) == {}
    assert (c.p, c.x_tc, c.direction, c.length) == (7.5, None, "stiff-to-soft", None)
    query = dict(urllib.parse.parse_qsl(loc.search[1:]))
    assert set(query) == set(state.URL_PARAMETERS)  # the link names the whole case
    assert from_query(query) == c.values()
    # the controls write the URL in the form of to_query ...
    c.param.update(lt=2.5, length=None, x_tc=12.0)
    query = dict(urllib.parse.parse_qsl(loc.search[1:]))
    assert {k: query[k] for k in ("p", "lt", "x_tc", "length")} == to_query(
        {"p": 7.5, "lt": 2.5, "x_tc": 12.0, "length": None}
    )
    assert query["length"] == "auto"
    # ... and a URL changed by the browser (back, forward) moves the controls
    loc.search = "?p=3.0&x_tc=auto&M=900.0"
    assert (c.p, c.x_tc, c.M, c.lt) == (3.0, None, 900.0, 2.5)


def test_location_sync_refuses_each_bad_value_alone():
    """A bad value in a link is refused by itself; the rest of the link loads."""
    from panel.io.location import Location

    loc = Location(search="?p=50&x_tc=auto&M=900&v_ratio=fast&direction=up&lt=2")
    c = CaseControls()
    refused = state.sync_location(c, loc)
    assert refused == {"p": 50.0, "v_ratio": "fast", "direction": "up"}
    assert (c.p, c.x_tc, c.M, c.lt) == (5.0, None, 900.0, 2.0)
    assert c.direction == "soft-to-stiff"
    text = dashboard.url_error_text(refused, c)
    for piece in ("`p` = 50.0 is outside [1, 20]", "`v_ratio` = 'fast'", "`direction`"):
        assert piece in text, text


# ------------------------------------------------------------------ presets


@pytest.mark.parametrize("key", list(state.PRESETS))
def test_presets_are_valid_dashboard_cases(key):
    c = CaseControls(M=500.0, zeta=0.3)
    c.apply_preset(key)
    assert c.M == 750.0 and c.zeta == 0.25  # everything else back to Table 1
    case = c.to_case()
    assert (case.numerics.dx, case.numerics.f_max) == (PAPER.dx, PAPER.f_max)
    assert case.track == Track()


def test_preset_values_are_the_papers():
    expect = {
        "fig6-soft-to-stiff": (5.0, "soft-to-stiff", 19.0, 0.1, 0.9, None),
        "fig6-stiff-to-soft": (5.0, "stiff-to-soft", 11.0, 0.1, 0.9, None),
        "fig8-soft-to-stiff": (10.0, "soft-to-stiff", 26.0, 0.1, 0.9, None),
        "fig8-stiff-to-soft": (10.0, "stiff-to-soft", 15.0, 0.1, 0.9, None),
        "fig4-validation": (5.0, "soft-to-stiff", 10.0, 0.0, 0.95, 20.0),
    }
    assert set(expect) == set(state.PRESETS)
    for key, (p, direction, x_tc, lt, v, length) in expect.items():
        case = CaseControls(**state.preset_values(key)).to_case()
        assert (
            case.transition.p,
            case.transition.direction,
            case.transition.x_tc,
            case.transition.lt,
            case.vehicle.v_ratio,
            case.numerics.length,
        ) == (p, direction, x_tc, lt, v, length)
    # a preset is a case: it leaves the CSV download's choice of load alone
    assert all(state.preset_values(k)["load"] == "oscillator" for k in expect)


# ------------------------------------------------------------------ figures


def test_figure_sources_hold_the_result_arrays(fig8_result):
    case, res = fig8_result
    figs = figures.build_figures(res, case)
    assert tuple(figs) == figures.FIGURES
    doc = Document()
    for fig in figs.values():
        doc.add_root(fig)
    drawn = [n for n in figures.SOURCES if n not in figures.FRAME_STORES]
    src = {name: doc.get_model_by_name(name) for name in drawn}
    assert all(isinstance(s, ColumnDataSource) for s in src.values())
    for name in figures.FIGURES:
        assert doc.get_model_by_name(name) is figs[name]

    hist = src["src_history"].data
    for name in ("t", "x", "Q", "w", "u", "w_dot", "u_dot", "P", "P_const"):
        np.testing.assert_array_equal(hist[name], getattr(res, name))
    np.testing.assert_array_equal(hist["w_const"], res.w_const)
    q0 = res.summary["Q0"]
    np.testing.assert_allclose(hist["Q_ratio"], res.Q / q0, rtol=1e-15)
    np.testing.assert_allclose(hist["w_mm"], res.w * 1e3, rtol=1e-15)
    np.testing.assert_allclose(hist["P_kW"], res.P * 1e-3, rtol=1e-15)

    losses = res.summary["contact_loss"]
    assert len(losses) == 2  # Fig. 8: two loss-of-contact events
    loss = src["src_contact_loss"].data
    np.testing.assert_array_equal(loss["t0"], [a for a, _ in losses])
    np.testing.assert_allclose(
        loss["x1"], [res.summary["v"] * b for _, b in losses], rtol=1e-15
    )
    f, amp = res.power_spectrum()
    np.testing.assert_array_equal(src["src_spectrum"].data["f"], f)
    np.testing.assert_array_equal(src["src_spectrum"].data["amp"], amp)
    np.testing.assert_allclose(
        src["src_cutoff"].data["f"],
        [
            cutoff_frequency(Track().rho, Track().k_soft),
            cutoff_frequency(Track().rho, 10 * Track().k_soft),
        ],
        rtol=1e-12,
    )
    stiff = src["src_stiffness"].data
    assert stiff["x"][0] == 0.0 and stiff["x"][-1] == res.summary["length"]
    np.testing.assert_allclose(stiff["k"][[0, -1]], [83.33e6, 833.3e6], rtol=1e-12)
    assert src["src_wheel"].data["x"] == [8.0]  # at the transition centre


def test_figures_have_units_hover_and_linked_x_ranges():
    figs = figures.build_figures()  # empty, as the dashboard starts
    for name, fig in figs.items():
        assert "[" in fig.xaxis[0].axis_label and "[" in fig.yaxis[0].axis_label
        assert any(isinstance(t, HoverTool) for t in fig.tools), name
        assert fig.legend[0].items, name
    x_range = figs["fig_force"].x_range
    for name in (*figures.HISTORY_FIGURES, "fig_stiffness"):
        assert figs[name].x_range is x_range
    assert figs["fig_spectrum"].x_range is not x_range


def test_abrupt_jump_profile_is_sharp():
    case = CaseControls(**state.preset_values("fig4-validation")).to_case()
    data = figures.stiffness_data(case, {"x_tc": 10.0, "length": 20.0, "v": 394.4})
    k = data["k"]
    left, right = data["x"] < 10.0 - 1e-6, data["x"] > 10.0 + 1e-6
    assert np.all(k[left] == 83.33e6) and np.all(k[right] == 5 * 83.33e6)


# ---------------------------------------------------------------- dashboard


def test_derived_quantities():
    c = CaseControls(p=10.0, v_ratio=0.5)
    d = derived_quantities(c)
    t = Track()
    assert d["c_soft"] == pytest.approx(c_ph_min(t.EI, t.rho, t.k_soft))
    assert d["c_soft"] == pytest.approx(415.2, abs=0.1)
    assert d["c_stiff"] == pytest.approx(c_ph_min(t.EI, t.rho, 10 * t.k_soft))
    assert d["v"] == pytest.approx(0.5 * d["c_soft"])
    assert d["q"] == pytest.approx(10**0.75)
    assert d["f_soft"] == pytest.approx(cutoff_frequency(t.rho, t.k_soft))
    assert d["x_tc"] == 19.0 and d["length"] is None
    assert derived_quantities(c, {"x_tc": 19.0, "length": 49.5})["length"] == 49.5
    c.EI = -1.0  # invalid: dashes, and no RuntimeWarning from a square root
    assert derived_quantities(c)["c_soft"] is None


def test_dashboard_shows_the_services_result():
    service = SolverService()
    dash = Dashboard(controls=CaseControls(**{**state.defaults(), **SMALL}))
    res = dash.wait()
    assert dash.state == "done"
    expected = service.solve(small_case())
    np.testing.assert_allclose(dash.sources["src_history"].data["Q"], expected.Q)
    assert f"{expected.summary['q_max_ratio']:.3f}" in dash._keys.object
    assert res.summary["x_tc"] == 8.0

    dash.controls.p = 3.0
    dash.wait()
    expected = service.solve(small_case(p=3.0))
    np.testing.assert_allclose(dash.sources["src_history"].data["Q"], expected.Q)
    # a non-ok run raises the banner with the solver's message
    assert expected.status != "ok"
    assert dash._banner.visible and expected.message in dash._banner.object

    text = dash._csv().getvalue().splitlines()
    assert text[0] == "t,x,Q,w,u,w_dot,u_dot,P,P_const"
    assert len(text) == len(expected.t) + 1
    dash.controls.load = "constant"
    row = dash._csv().getvalue().splitlines()[1].split(",")
    assert float(row[2]) == 80e3 and math.isnan(float(row[4]))
    assert dash._download.filename.endswith("_constant.csv")


def test_dashboard_invalid_input_is_not_solved():
    dash = Dashboard(controls=CaseControls(**{**state.defaults(), **SMALL}))
    dash.wait()
    before = dash.result
    dash.controls.zeta = 0.99
    assert dash.state == "invalid"
    alert = dash._field_errors["zeta"]
    assert alert.visible and "`zeta` = 0.99" in alert.object
    assert dash.result is before
    dash.controls.zeta = 0.25
    dash.wait()
    assert dash.state == "done" and not alert.visible
    # a length too short is found by the solver at run time: same path
    dash.controls.length = 8.5
    dash.wait()
    assert dash.state == "invalid"
    assert dash._field_errors["length"].visible
    assert "`length`" in dash._field_errors["length"].object


def test_invalid_input_is_named_at_the_top_and_the_figures_marked_stale():
    dash = Dashboard(controls=CaseControls(**{**state.defaults(), **SMALL, "dx": 5.0}))
    # nothing was solved: the page says why instead of "computing"
    assert dash.state == "invalid" and dash.result is None
    assert dash._error.visible and "`dx` = 5" in dash._error.object
    assert "advanced card" in dash._error.object and not dash._advanced.collapsed
    assert dash._notice.visible and "Nothing to show yet" in dash._notice.object
    dash.controls.dx = 0.1
    dash.wait()
    assert dash.state == "done" and not dash._notice.visible
    assert not dash._error.visible
    dash.controls.zeta = 0.99  # refused: the figures are the last solved case's
    assert dash._notice.visible and "last solved case" in dash._notice.object


def test_a_typed_value_outside_a_slider_is_refused_with_a_message():
    dash = Dashboard(controls=CaseControls(**{**state.defaults(), **SMALL}))
    dash.wait()
    gen = dash._generation
    slider, alert = dash._sliders["p"], dash._slider_errors["p"]
    slider.value = 50.0  # what typing 50 in the slider's box does
    assert slider.value == 5.0 and dash.controls.p == 5.0
    assert alert.visible
    assert alert.object == "`p` = 50 is outside the slider's range [1, 20]: kept 5."
    assert dash._generation == gen  # nothing was submitted
    slider.value = 12.0
    assert not alert.visible
    # a keyboard step's float noise does not reach the case (or the URL)
    dash._from_slider("p", type("Event", (), {"new": 5.4 + 0.1})())
    assert dash.controls.p == 5.5
    dash.wait()


def test_a_sliders_release_skips_panels_debounce():
    """`dashboard.undebounced`: Panel handles a browser's change of a property in
    a widget's `_priority_changes` at once, any other after `_debounce` (50 ms);
    both still mean that in this Panel, every part of every slider that sends
    the case's value lists value and value_throttled, and no other widget of
    the class was changed."""
    import inspect

    import panel as pn
    from panel.reactive import Syncable

    assert Syncable._debounce > 0
    source = inspect.getsource(Syncable._server_change)
    assert "_priority_changes" in source and "_debounce" in source
    dash = Dashboard(controls=CaseControls(**{**state.defaults(), **SMALL}))
    for w in dash._sliders.values():
        for part in dashboard.EDITABLE_PARTS:
            changes = set(getattr(w, part)._priority_changes)
            assert {"value", "value_throttled"} <= changes
    assert "value" not in pn.widgets.FloatInput._priority_changes
    assert "value" not in pn.widgets.FloatSlider._priority_changes
    dash.wait()


def test_url_errors_name_only_the_refused_values():
    controls = CaseControls(**{**state.defaults(), "x_tc": 8.0, "length": 20.0})
    text = dashboard.url_error_text({"x_tc": 8, "length": 20, "p": 50}, controls)
    assert text == "Ignored in the link: `p` = 50 is outside [1, 20]; kept 5.0."
    text = dashboard.url_error_text({"direction": "up"}, controls)
    assert text.startswith("Ignored in the link: `direction` = 'up' is not one of")
    assert dashboard.url_error_text({"x_tc": 8}, controls) == ""


def test_status_banner_says_what_to_change():
    for status, change in [
        ("unsettled", "increase the computational length L"),
        ("unresolved", "raise f_max or refine dx"),
        ("unstable", "a result about the physics"),
        ("diverged", "not meaningful"),
    ]:
        text = dashboard.status_text(status, "the solver's message")
        assert change in text and text.endswith("the solver's message)")


class BlockingService:
    """Holds every solve at its first progress report until `release` is set."""

    def __init__(self, result):
        self.result = result
        self.release = threading.Event()
        self.started = []
        self.finished = []
        self.lock = threading.Lock()

    def solve(self, case, progress=None, stream=None):
        with self.lock:
            self.started.append(case)
        assert self.release.wait(30)
        progress("green", 0.5)  # raises when a newer request has arrived
        with self.lock:
            self.finished.append(case)
        return self.result


def test_newest_request_wins(fig8_result):
    case, res = fig8_result
    service = BlockingService(res)
    dash = Dashboard(
        controls=CaseControls(**state.preset_values("fig8-soft-to-stiff")),
        service=service,
    )
    first = dash._future
    for p in (10.5, 11.0, 12.0):
        dash.controls.p = p
    service.release.set()
    dash.wait()
    first.result(30)
    # at most the two pool workers started; only the newest case finished
    assert len(service.started) <= 3
    assert [c.transition.p for c in service.finished] == [12.0]
    assert dash.state == "done" and dash.case.transition.p == 12.0


FIG8_SHORT = {**state.preset_values("fig8-soft-to-stiff"), **SMALL, "length": 18.0}


def released(res) -> BlockingService:
    service = BlockingService(res)
    service.release.set()
    return service


def test_animation_frames_are_the_solvers_snapshots(fig8_result):
    """The animation holds Result.field at FRAMES times from 0 to the end of the
    march; a frame shows that snapshot, the wheel at x = v t on it and on k(x)."""
    case, res = fig8_result
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=released(res))
    dash.wait()
    times = figures.frame_times(res)
    assert len(times) == figures.FRAMES
    assert times[0] == 0.0 and times[-1] == pytest.approx(res.t[-1], abs=1e-12)
    x, t_used, w = res.field(times)
    frames = dash.sources["src_frames"].data
    np.testing.assert_array_equal(frames["x"], x)
    for i in range(len(times)):  # mm; the dashboard solves them in one call
        np.testing.assert_array_equal(frames[f"w{i}"], w[i] * 1e3)
    info = dash.sources["src_frame_times"].data
    v = res.summary["v"]
    np.testing.assert_allclose(info["x"], v * t_used, rtol=1e-12)
    # the player starts where the wheel is nearest the transition centre
    p = dash._player
    assert (p.start, p.end, p.disabled) == (0, len(times) - 1, False)
    assert abs(info["x"][p.value] - 8.0) <= v * (times[1] - times[0]) / 2 + 1e-9
    k = 31
    dash.show_frame(k)
    np.testing.assert_array_equal(dash.sources["src_frame"].data["w_mm"], w[k] * 1e3)
    wheel = dash.sources["src_frame_wheel"].data
    assert wheel["x"] == [pytest.approx(v * t_used[k])]
    assert wheel["u_mm"] == [pytest.approx(1e3 * np.interp(t_used[k], res.t, res.u))]
    assert dash.sources["src_wheel"].data["k_MN"] == [pytest.approx(833.3)]  # stiff
    assert f"{1e3 * t_used[k]:.2f} ms" in dash.figures["fig_deflection"].title.text
    lo, hi = figures.frame_range(frames)
    y = dash.figures["fig_deflection"].y_range
    assert (y.start, y.end) == (lo, hi) and lo < 1e3 * w.min() and hi > 1e3 * w.max()


@pytest.mark.skipif(shutil.which("node") is None, reason="needs Node.js")
@pytest.mark.parametrize("wheels", [1, 3])
def test_frame_js_mirrors_frame_view(wheels):
    """FRAME_JS (the browser side of show_frame), run by Node.js on a frame of
    one wheel and of three, sets exactly the columns frame_view gives (the
    same numbers), and the title."""
    info = {"t": [0.0, 0.1], "x": [0.0, 4.0], "k_MN": [83.3, 83.3]}
    info.update(w_mm=[1.0, 1.5], u_mm=[0.5, 0.7])
    for k in range(2, wheels + 1):
        info.update({f"x_{k}": [-k, 4.0 - k], f"t_{k}": [-k / 40, (4.0 - k) / 40]})
        info.update({f"k_MN_{k}": [80.0 + k, 81.0 + k]})
        info.update({f"w_mm_{k}": [0.1 * k, 0.2 * k], f"u_mm_{k}": [0.3 * k, k]})
    frames = {"x": [0.0, 1.0], "w0": [1.0, 2.0], "w1": [3.0, 4.0]}
    view = figures.frame_view(frames, info, 1)
    script = (
        "const cb_obj = {value: 1};"
        f"const info = {{data: {json.dumps(info)}}};"
        f"const frames = {{data: {json.dumps(frames)}}};"
        "const field = {}, wheel_a = {}, wheel = {}, fig = {title: {}};"
        f"(function () {{ {figures.FRAME_JS} }})();"
        "console.log(JSON.stringify({src_frame: field.data,"
        " src_frame_wheel: wheel_a.data, src_wheel: wheel.data,"
        " title: fig.title.text}));"
    )
    out = subprocess.run(
        ["node", "-e", script], capture_output=True, text=True, check=True, timeout=30
    )
    got = json.loads(out.stdout)
    assert got.pop("title") == figures.frame_title(0.1)
    assert got == json.loads(json.dumps(view))
    assert len(got["src_frame_wheel"]["x"]) == wheels


def test_history_plots_against_time_or_position(fig8_result):
    case, res = fig8_result
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=released(res))
    dash.wait()

    def fields():
        out = []
        for name in figures.ABSCISSA_FIGURES:
            for r in dash.figures[name].renderers:
                out += [getattr(r.glyph, a, None) for a in ("x", "x0", "x1")]
        return [f for f in out if isinstance(f, str)]

    before = fields()
    assert set(before) <= {"x", "x0", "x1", "x_tc"} and "x" in before
    dash._abscissa.value = "t"
    assert figures.abscissa(dash.figures) == "t"
    assert set(fields()) <= {"t", "t0", "t1", "t_tc"} and len(fields()) == len(before)
    for name in figures.ABSCISSA_FIGURES:
        assert dash.figures[name].xaxis[0].axis_label == "time t = x / v [s]"
    # every time column holds the same instant as its position twin: t = x / v
    v = res.summary["v"]
    tr = dash.sources["src_transition"].data
    assert tr["t_tc"] == [pytest.approx(tr["x_tc"][0] / v)]
    st = dash.sources["src_stiffness"].data
    np.testing.assert_allclose(st["t"], st["x"] / v, rtol=1e-14)
    loss = dash.sources["src_contact_loss"].data
    np.testing.assert_allclose(loss["x0"], v * np.asarray(loss["t0"]), rtol=1e-14)
    # the shared x range fits the data (and reset returns there)
    x_range = dash.figures["fig_force"].x_range
    t_end = max(res.t[-1], st["t"][-1])
    assert (x_range.start, x_range.end) == (
        pytest.approx(-0.02 * t_end),
        pytest.approx(1.02 * t_end),
    )
    assert x_range.reset_end == x_range.end
    # the animation stays in position
    assert dash.figures["fig_deflection"].renderers[-1].glyph.x == "x"
    dash._abscissa.value = "x"
    assert fields() == before
    length = res.summary["length"]
    assert x_range.end == pytest.approx(1.02 * length)


def test_key_figures_text(fig8_result):
    _, res = fig8_result
    text = key_figures_markdown(res, 0.5)
    assert "2 event(s)" in text and f"{res.summary['q_max_ratio']:.3f}" in text
    assert key_figures_markdown(None) == "*no result yet*"


def test_serve_options():
    import argparse

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args([])
    assert (args.address, args.port, args.num_threads, args.num_procs) == (
        "127.0.0.1",
        5006,
        None,
        1,
    )
    assert websocket_origins("127.0.0.1", 5006) == ["localhost:5006", "127.0.0.1:5006"]
    assert websocket_origins("0.0.0.0", 80, ["example.org"]) == ["example.org"]
    assert "my-host:5006" in websocket_origins("my-host", 5006)


def test_csv_is_the_cli_format(fig8_result):
    from app.outputs import CSV_COLUMNS

    case, res = fig8_result
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=released(res))
    dash.wait()
    data = np.loadtxt(io.StringIO(dash._csv().getvalue()), delimiter=",", skiprows=1)
    assert data.shape == (len(res.t), len(CSV_COLUMNS))
    np.testing.assert_allclose(data[:, 2], res.Q, rtol=1e-8)


# ---------------------------------------------------------------- streaming


def chunk(n0, n, value=1.0):
    return {"t": np.arange(n0, n0 + n, dtype=float), "Q": np.full(n, value)}


def test_chunk_buffer_coalesces_restarts_and_drops():
    now = [100.0]
    buf = ChunkBuffer(interval=0.1, clock=lambda: now[0])
    # the first chunk asks for a flush; the next ones wait for it
    assert buf.put(1, 0, chunk(0, 3)) is True
    assert [buf.put(1, n0, chunk(n0, 3)) for n0 in (3, 6, 9)] == [False] * 3
    assert buf.scheduled and buf.wait() == 0.0
    gen, restart, cols = buf.take()
    assert (gen, restart) == (1, True)
    np.testing.assert_array_equal(cols["t"], np.arange(12.0))
    assert buf.take() is None and not buf.scheduled
    # within the interval of the last push: wait, then an append (no restart)
    assert buf.put(1, 12, chunk(12, 2)) is True
    now[0] += 0.04
    assert buf.wait() == pytest.approx(0.06)
    now[0] += 0.06
    assert buf.wait() == 0.0
    gen, restart, cols = buf.take()
    assert not restart and list(cols["t"]) == [12.0, 13.0]
    # n0 = 0 again (the march re-run after a length extension): a replacement
    buf.put(1, 14, chunk(14, 2))
    buf.put(1, 0, chunk(0, 4, 2.0))
    gen, restart, cols = buf.take()
    assert restart and list(cols["t"]) == [0.0, 1.0, 2.0, 3.0]
    assert list(cols["Q"]) == [2.0] * 4
    # a newer generation replaces; an older one is dropped
    assert buf.put(2, 0, chunk(0, 2, 3.0)) is True
    assert buf.put(1, 4, chunk(4, 2)) is False
    assert buf.take()[:2] == (2, True)
    # closed: the final result is shown, late chunks are dropped
    buf.put(2, 2, chunk(2, 2))
    buf.close(2)
    assert buf.take() is None
    assert buf.put(2, 4, chunk(4, 2)) is False and buf.take() is None
    assert buf.pushes == 4


def test_chunk_buffer_holds_a_generations_first_push():
    """first = 0.3 s: a generation's first push waits 0.3 s after its first
    chunk, so a run that finishes meanwhile (its result closes the generation)
    pushes nothing; later chunks and the next generation follow the rules
    above (the interval after a push, the first delay per generation)."""
    now = [100.0]
    buf = ChunkBuffer(interval=0.1, clock=lambda: now[0], first=0.3)
    assert buf.put(1, 0, chunk(0, 3)) is True
    assert buf.wait() == pytest.approx(0.3)
    now[0] += 0.1
    assert buf.wait() == pytest.approx(0.2)
    buf.close(1)  # the result is shown first
    assert buf.take() is None and buf.pushes == 0
    assert buf.put(2, 0, chunk(0, 3)) is True
    assert buf.wait() == pytest.approx(0.3)
    now[0] += 0.3
    assert buf.wait() == 0.0 and buf.take()[:2] == (2, True)
    buf.put(2, 3, chunk(3, 3))
    assert buf.wait() == pytest.approx(0.1)  # the interval, not the first delay


class FakeDoc:
    """A served session's document: callbacks are queued, the test runs them."""

    def __init__(self):
        self.session_context = type("Ctx", (), {"id": "fake-session"})()
        self.ticks = []
        self.timeouts = []
        self.lock = threading.Lock()

    def add_next_tick_callback(self, fn):
        with self.lock:
            self.ticks.append(fn)

    def add_timeout_callback(self, fn, ms):
        with self.lock:
            self.timeouts.append((fn, ms))

    def run(self) -> int:
        """Run the queued next-tick callbacks (in order); their number."""
        with self.lock:
            ticks, self.ticks = self.ticks, []
        for fn in ticks:
            fn()
        return len(ticks)


class ImmediateLoop:
    """An event loop whose add_callback runs the callable on the calling thread."""

    def add_callback(self, fn, *args):
        fn(*args)


class StreamingService:
    """Streams a real result's histories block by block like the march does.

    The second call (the first served request) streams `first` blocks, pauses at
    `gate`, then restarts at n0 = 0 (as after a length extension) and streams
    every block. Later calls wait for `hold`, then stream every block.
    `delivered[call]` lists the n0 of the blocks the dashboard accepted."""

    HIST = figures.HISTORY_SI

    def __init__(self, result, first=12, blocks=25):
        self.result = result
        self.first, self.blocks = first, blocks
        self.at_gate, self.gate, self.hold = (threading.Event() for _ in range(3))
        self.delivered = {}
        self.calls = 0
        self.lock = threading.Lock()

    def _blocks(self):
        n = len(self.result.t)
        size = n // self.blocks + 1
        for n0 in range(0, n, size):
            cols = {k: getattr(self.result, k)[n0 : n0 + size] for k in self.HIST}
            yield n0, cols

    def solve(self, case, progress=None, stream=None):
        with self.lock:
            self.calls += 1
            call = self.calls
        got = self.delivered.setdefault(call, [])
        blocks = list(self._blocks())
        if call == 2:
            for n0, cols in blocks[: self.first]:
                stream(n0, cols)
                got.append(n0)
            self.at_gate.set()
            assert self.gate.wait(30)
        elif call > 2:
            assert self.hold.wait(30)
        if call > 1:
            for n0, cols in blocks:
                stream(n0, cols)  # raises once a newer request has arrived
                got.append(n0)
        return self.result


def served_dashboard(res):
    """A dashboard whose first (unserved) request is done, now 'served' by a
    FakeDoc, with a clock the test moves."""
    service = StreamingService(res)
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=service)
    dash.wait()
    # the worker threads' calls reach the document at once (as if through the loop)
    dash._session = SessionThread(FakeDoc(), loop=ImmediateLoop())
    dash._doc = dash._session.doc
    now = [0.0]
    dash._stream = ChunkBuffer(clock=lambda: now[0])
    return dash, service, now


def test_streamed_histories_grow_then_the_result_replaces_them(fig8_result):
    case, res = fig8_result
    dash, service, now = served_dashboard(res)
    doc, src = dash._doc, dash.sources["src_history"]
    dash.controls.M = 760.0  # a new request (the service still returns res)
    assert service.at_gate.wait(30)
    # twelve blocks arrived, coalesced: one flush waits on the document's thread
    assert len(doc.ticks) == 1 and doc.run() == 1
    size = len(res.t) // service.blocks + 1
    n = service.first * size
    assert len(src.data["t"]) == n
    np.testing.assert_array_equal(src.data["Q"], res.Q[:n])
    np.testing.assert_allclose(src.data["Q_ratio"], res.Q[:n] / 80e3, rtol=1e-15)
    np.testing.assert_array_equal(src.data["w_dot"], res.w_dot[:n])
    assert dash.state == "running" and "streamed" in dash._stage.object
    now[0] += 1.0
    service.gate.set()  # the march restarts at n0 = 0 and runs to the end
    dash.wait()
    # the second flush, the final result and the animation's callbacks
    flush = doc.ticks[0]
    flush()
    np.testing.assert_array_equal(src.data["t"], res.t)  # replaced, not appended
    np.testing.assert_array_equal(src.data["Q"], res.Q)
    # no pile-up: two flushes for 12 + 25 blocks
    assert dash._stream.pushes == 2
    doc.run()
    assert dash.state == "done"
    for name in figures.HISTORY_SI:
        np.testing.assert_array_equal(src.data[name], getattr(res, name))


def test_superseded_request_stops_streaming(fig8_result):
    case, res = fig8_result
    dash, service, now = served_dashboard(res)
    doc, src = dash._doc, dash.sources["src_history"]
    shown = dict(src.data)
    dash.controls.M = 760.0
    superseded = dash._future
    assert service.at_gate.wait(30)
    assert len(doc.ticks) == 1  # the flush of twelve streamed blocks
    dash.controls.M = 770.0  # newer, before that flush has run
    doc.run()
    # the superseded request's blocks never reached the plots
    assert src.data["t"] is shown["t"] and src.data["Q"] is shown["Q"]
    service.gate.set()  # its march goes on: the next block stops it
    superseded.result(30)
    service.hold.set()
    deadline = time.monotonic() + 30
    while dash.state != "done" or doc.ticks:
        doc.run()
        assert time.monotonic() < deadline, dash.state
        time.sleep(0.01)
    blocks = len(list(service._blocks()))
    assert service.delivered[2] == [n0 for n0, _ in service._blocks()][: service.first]
    assert len(service.delivered[3]) == blocks
    assert dash.case.vehicle.M == 770.0
    np.testing.assert_array_equal(src.data["Q"], res.Q)


def test_a_destroyed_session_lets_go_of_its_state(fig8_result):
    case, res = fig8_result
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=released(res))
    dash.wait()
    assert dash.result is res and dash._frames is not None
    gen = dash._generation
    dash._on_destroyed(None)
    assert dash._generation == gen + 1  # a running solve stops at its next report
    assert dash.result is None and dash._frames is None
    ref = weakref.ref(dash)
    del dash
    gc.collect()
    assert ref() is None  # nothing process-wide (pools, services) holds a session


class StagedService:
    """Reports the Green's function stage half done, then waits for `go`."""

    def __init__(self, result):
        self.result = result
        self.reported, self.go = threading.Event(), threading.Event()

    def solve(self, case, progress=None, stream=None):
        progress("green", 0.5)
        self.reported.set()
        assert self.go.wait(30)
        progress("initial", 1.0)
        return self.result


def test_progress_shows_the_greens_function_stage(fig8_result):
    case, res = fig8_result
    service = StagedService(res)
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=service)
    assert service.reported.wait(30)
    lo, hi = STAGE_SPAN["green"]
    assert dash.state == "running" and dash._progress.active
    assert dash._progress.value == int(lo + 0.5 * (hi - lo))
    # the bar shows the whole request, the words the stage's own progress
    assert dash._stage.object == "Green's function 50 %"
    service.go.set()
    dash.wait()
    assert dash.state == "done" and dash._progress.value == 100
    assert not dash._progress.active and dash._stage.object.startswith("done in")


class MarchOnlyService(StagedService):
    """A known track: only the march runs; it reports 40 % done, then waits."""

    def solve(self, case, progress=None, stream=None):
        progress("march", 0.4)
        self.reported.set()
        assert self.go.wait(30)
        progress("march", 1.0)
        return self.result


def test_a_march_alone_fills_the_progress_bar(fig8_result):
    case, res = fig8_result
    service = MarchOnlyService(res)
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=service)
    assert service.reported.wait(30)
    # not 90 + 0.4 * 10 %: the bar would look full while most of the work is left
    assert dash._progress.value == 40
    assert dash._stage.object == "contact-force march 40 %"
    service.go.set()
    dash.wait()
    assert dash.state == "done" and dash._progress.value == 100


def test_resolution_buttons_set_dx_and_f_max_and_solve(fig8_result):
    """The advanced card's Draft button asks for dx 0.1 m, 2 kHz, Paper resolution
    for the paper's 0.05 m, 8 kHz (the defaults); each press solves that case."""
    case, res = fig8_result
    service = released(res)
    dash = Dashboard(controls=CaseControls(**FIG8_SHORT), service=service)
    dash.wait()
    dash._resolutions["paper"].clicks += 1
    dash.wait()
    assert (dash.controls.dx, dash.controls.f_max) == (0.05, 8000.0)
    n = service.finished[-1].numerics
    assert (n.dx, n.f_max) == (PAPER.dx, PAPER.f_max)
    dash._resolutions["draft"].clicks += 1
    dash.wait()
    n = service.finished[-1].numerics
    assert (n.dx, n.f_max) == (0.1, 2000.0)
    assert service.finished[-1].transition == service.finished[-2].transition


def test_vehicle_selector_solves_the_preset_and_shows_its_body(tmp_path):
    """Choosing 'coach' sets the preset's fields (the advanced inputs show
    them), solves that vehicle, fills the accelerations figure with the
    result's sprung histories and shows it, and the CSV download carries their
    columns; editing a field makes the vehicle 'custom'; back to 'one-mass'
    hides the figure again."""
    from solver.presets import PRESETS

    service = SolverService(directory=tmp_path)
    dash = Dashboard(
        controls=CaseControls(**{**state.defaults(), **SMALL}), service=service
    )
    dash.wait()
    assert not dash.figures["fig_vehicle"].visible
    dash._vehicle.value = "coach"
    dash.wait()
    coach = PRESETS["coach"].vehicle
    assert dash.case.vehicle == replace(coach, v_ratio=dash.case.vehicle.v_ratio)
    assert dash._inputs["m_body"].value == coach.m_body
    assert dash.figures["fig_vehicle"].visible
    hist = dash.sources["src_history"].data
    assert np.array_equal(hist["a_body"], dash.result.sprung["body"][1])
    header = dash._csv().readline().strip().split(",")
    assert header[-4:] == ["u_bogie", "a_bogie", "u_body", "a_body"]
    dash._inputs["k_secondary"].value = 2e6
    dash.wait()
    assert dash.controls.vehicle == "custom"
    assert dash.case.vehicle.k_secondary == 2e6
    dash._vehicle.value = "one-mass"
    dash.wait()
    assert dash.case.vehicle == Vehicle(v_ratio=dash.case.vehicle.v_ratio)
    assert not dash.figures["fig_vehicle"].visible
    assert np.isnan(dash.sources["src_history"].data["a_body"]).all()


def test_a_car_shows_every_wheels_contact_force(tmp_path):
    """Choosing 'coach-car' solves the whole coach (the solver's car, the same
    numbers as `simulate`): the contact-force figure shows each further wheel's
    Q/Q0 (the result's, with its legend entry), the key figures list every
    wheel, the CSV download carries Q_2 .. P_4, and the animation shows the
    field under all four wheels (`Result.field`) with a marker at each
    (x = v t - d_i, at its u); back to 'one-mass' hides the further wheels
    again."""
    from solver.presets import PRESETS
    from solver.simulate import simulate

    service = SolverService(directory=tmp_path)
    small = {**SMALL, "length": 45.0 + 22.4}
    dash = Dashboard(
        controls=CaseControls(**{**state.defaults(), **small}), service=service
    )
    dash.wait()
    dash._vehicle.value = "coach-car"
    dash.wait()
    car = replace(PRESETS["coach-car"].vehicle, v_ratio=dash.case.vehicle.v_ratio)
    assert dash.case.vehicle == car
    assert dash._inputs["bogie_distance"].value == 19.9
    direct = simulate(dash.case.track, dash.case.transition, car, dash.case.numerics)
    hist = dash.sources["src_history"].data
    for i in (2, 3, 4):
        expect = direct.wheels[i - 2]["Q"] / car.Q0
        assert np.array_equal(hist[f"Q_ratio_{i}"], expect), i
        line = dash.figures["fig_force"].select_one({"name": f"line_Q_ratio_{i}"})
        assert line.visible
    assert "wheel 4 (22.4 m behind)" in dash._keys.object
    header = dash._csv().readline().strip().split(",")
    assert header[-4:] == ["Q_4", "w_4", "u_4", "P_4"]
    # the animation: the field under all four wheels, each wheel on it
    times = figures.frame_times(direct)
    x, t_used, w = direct.field(times)
    frames = dash.sources["src_frames"].data
    assert np.allclose(frames["w5"], 1e3 * w[5], rtol=0, atol=1e-9)
    assert dash.figures["fig_deflection"].x_range.start == -22.4
    dash.show_frame(20)
    wheel = dash.sources["src_frame_wheel"].data
    x_lead = direct.summary["v"] * t_used[20]
    assert wheel["x"] == pytest.approx([x_lead - d for d in car.offsets])
    us = [direct.u] + [wh["u"] for wh in direct.wheels]
    expect = [1e3 * np.interp(t_used[20], direct.t, u) for u in us]
    assert wheel["u_mm"] == pytest.approx(expect)
    assert len(dash.sources["src_wheel"].data["k_MN"]) == 4
    dash._vehicle.value = "one-mass"
    dash.wait()
    line = dash.figures["fig_force"].select_one({"name": "line_Q_ratio_2"})
    assert not line.visible
    assert np.isnan(dash.sources["src_history"].data["Q_ratio_2"]).all()


def test_rail_dip_is_solved_on_the_known_track_and_drawn(tmp_path):
    """A dip typed into the advanced card: only the march runs (the track comes
    from the cache), the rail figure appears with r(x) of the dip over [0, L],
    the displacement figure's rail line and the CSV download carry the rail top
    under the wheel; depth 0 is the straight rail again (figure hidden)."""
    from solver.params import RailGeometry

    service = SolverService(directory=tmp_path)
    dash = Dashboard(
        controls=CaseControls(**{**state.defaults(), **SMALL}), service=service
    )
    dash.wait()
    assert not dash.figures["fig_rail"].visible
    dash._inputs["dip_at"].value = -2.0
    dash._inputs["dip_depth"].value = 1e-3
    dash.wait()
    assert dash.case.rail == RailGeometry(dip_depth=1e-3, dip_at=-2.0)
    assert dash.result.summary["cache_layer"] == "response"
    assert dash.figures["fig_rail"].visible
    rail = dash.sources["src_rail"].data
    x_tc = dash.result.summary["x_tc"]
    assert min(rail["r_mm"]) == pytest.approx(-1.0, abs=1e-3)  # the dip's bottom
    assert rail["x"][int(np.argmin(rail["r_mm"]))] == pytest.approx(x_tc - 2, abs=0.02)
    hist = dash.sources["src_history"].data
    assert np.array_equal(hist["r_mm"], dash.result.r * 1e3)
    assert dash._csv().readline().strip().split(",")[-1] == "r"
    dash._inputs["dip_depth"].value = 0.0
    dash.wait()
    assert dash.case.rail.straight and not dash.figures["fig_rail"].visible
    assert np.isnan(dash.sources["src_history"].data["r_mm"]).all()
    assert len(dash.sources["src_rail"].data["x"]) == 0


def test_track_picker_bridge_and_uploaded_profiles(tmp_path):
    """The track picker: a bridge gets its structure (20 m) and both changes of
    stiffness drawn; a measured profile is refused until one is uploaded, a bad
    upload is named by row and column and not solved, a good one is solved and
    drawn as k(x); an uploaded rail profile is added to the rail, and cleared."""
    from solver.params import Transition

    service = SolverService(directory=tmp_path)
    small = {**SMALL, "length": 60.0}
    dash = Dashboard(
        controls=CaseControls(**{**state.defaults(), **small}), service=service
    )
    dash.wait()
    slider = dash._sliders["structure_length"]
    assert not slider.visible and not dash._profile_upload.visible
    dash._track_select.value = "bridge"
    dash.wait()
    assert dash.case.transition.structure_length == 20.0 and slider.visible
    release = type("Event", (), {"new": 12.5})()  # what a slider release sends
    dash._from_slider("structure_length", release)
    dash.wait()
    assert dash.case.transition.structure_length == 12.5
    assert slider.value == 12.5
    dash._from_slider("structure_length", type("Event", (), {"new": 20.0})())
    dash.wait()
    bands = dash.sources["src_transition"].data
    assert bands["x_tc"] == pytest.approx([8.0, 28.0], abs=1e-12)
    k = dash.sources["src_stiffness"].data
    k_mid = np.interp([4.0, 18.0, 40.0], k["x"], k["k"])
    assert k_mid == pytest.approx([83.33e6, 5 * 83.33e6, 83.33e6], rel=1e-12)
    dash._track_select.value = "profile"
    dash.wait()
    assert dash._profile_upload.visible
    assert "upload a stiffness profile" in dash._error.object
    dash._profile_upload.filename = "bad.csv"
    dash._profile_upload.value = b"x,k\n0,8e7\n1,-3\n"
    assert "row 3, column 'k'" in dash._profile_status.object
    assert dash._profile_status.alert_type == "danger"
    assert dash.controls.profile is None
    text = b"# culvert\nx,k\n700,8.333e7\n701,3e8\n705,3e8\n706,8.333e7\n"
    dash._profile_upload.filename = "culvert.csv"
    dash._profile_upload.value = text
    dash.wait()
    assert "culvert.csv: 4 samples" in dash._profile_status.object
    assert dash.case.transition.profile == (
        (700.0, 701.0, 705.0, 706.0),
        (8.333e7, 3e8, 3e8, 8.333e7),
    )
    k = dash.sources["src_stiffness"].data
    assert np.interp(8.0 + 3.0, k["x"], k["k"]) == pytest.approx(3e8, rel=1e-12)
    direct = simulate_case(dash.case)
    assert np.array_equal(dash.result.Q, direct.Q)
    dash._rail_upload.filename = "trough.csv"
    dash._rail_upload.value = b"s,r\n-4,0\n-2,-0.001\n0,0\n"
    dash.wait()
    assert dash.case.rail.rail_profile == ((-4.0, -2.0, 0.0), (0.0, -0.001, 0.0))
    assert dash.figures["fig_rail"].visible
    dash._rail_clear.clicks += 1
    dash.wait()
    assert dash.case.rail.straight and not dash.figures["fig_rail"].visible
    dash._track_select.value = "transition"
    dash.wait()
    assert dash.case.transition == Transition(x_tc=8.0)


def simulate_case(case):
    from solver.simulate import simulate

    return simulate(
        case.track, case.transition, case.vehicle, case.numerics, rail=case.rail
    )


def test_derived_quantities_of_a_measured_profile():
    """For an uploaded profile the derived speeds and cut-offs are its own: the
    softer side's c_ph,min (the speed's reference) and the stiffest sample's."""
    c = CaseControls(**{**state.defaults(), **SMALL})
    c.param.update(
        track="profile", profile=((0.0, 1.0, 2.0), (2e8, 6e8, 1e8)), profile_name="p"
    )
    d = derived_quantities(c)
    assert d["c_soft"] == pytest.approx(c_ph_min(c.EI, c.rho, 1e8), rel=1e-14)
    assert d["c_stiff"] == pytest.approx(c_ph_min(c.EI, c.rho, 6e8), rel=1e-14)
    assert d["q"] == pytest.approx(6.0**0.75, rel=1e-14)
    assert d["f_stiff"] == pytest.approx(cutoff_frequency(c.rho, 6e8), rel=1e-14)
    assert d["v"] == pytest.approx(0.9 * d["c_soft"], rel=1e-14)


def test_update_sources_leaves_unchanged_sources_alone():
    """A source whose columns would not change is not reassigned (the page
    neither receives nor redraws it); any changed value, NaN equal to NaN,
    a new column or a new length is sent."""
    src = {"s": ColumnDataSource(data={"x": [0.0, 1.0], "y": [np.nan, 2.0]})}
    before = src["s"].data
    figures.update_sources(src, {"s": {"x": np.array([0.0, 1.0]), "y": [np.nan, 2.0]}})
    assert src["s"].data is before
    for new in (
        {"x": [0.0, 1.0], "y": [np.nan, 2.5]},
        {"x": [0.0, 1.0], "y": [np.nan, 2.0], "z": [1, 2]},
        {"x": [0.0, 1.0, 2.0], "y": [np.nan, 2.0, 3.0]},
        {"x": ["a", "b"], "y": [np.nan, 2.0]},
    ):
        figures.update_sources(src, {"s": new})
        assert list(src["s"].data["x"]) == list(new["x"])
        assert src["s"].data is not before
        before = src["s"].data
