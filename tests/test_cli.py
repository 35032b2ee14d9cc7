"""Tests of the `transzone` command line (app.cli) at a reduced resolution."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from app import cli, outputs
from app.cli import exits
from solver.params import Numerics, Track, Transition, Vehicle
from solver.simulate import simulate

COLUMNS = ["t", "x", "Q", "w", "u", "w_dot", "u_dot", "P", "P_const"]
# Reduced resolution; the length is long enough for the run to settle ('ok').
QUICK = ["--dx", "0.1", "--f-max", "2000", "--x-tc", "6", "--length", "40"]
# Too short a domain: the contact force has not settled ('unsettled').
SHORT = ["--dx", "0.1", "--f-max", "2000", "--x-tc", "6", "--length", "16"]
SUMMARY_KEYS = {
    "c_ph_min",
    "v",
    "x_tc",
    "length",
    "dt",
    "dx",
    "f_max",
    "q_max_ratio",
    "q_min_ratio",
    "contact_loss",
    "energy_difference",
    "status",
    "message",
    "elapsed_s",
    "inputs",
    "load",
}


def _case(length):
    return (
        Track(),
        Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=6.0),
        Vehicle(v_ratio=0.9, M=750.0, Q0=80e3),
        Numerics(dx=0.1, f_max=2000.0, length=length),
    )


@pytest.fixture(scope="module")
def reference():
    """The QUICK case computed through the API."""
    return simulate(*_case(40.0))


def read_csv(path):
    with open(path) as fh:
        header = fh.readline().strip()
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data


def assert_matches(data, columns):
    assert data.shape == (len(columns["t"]), len(COLUMNS))
    for i, name in enumerate(COLUMNS):
        assert np.allclose(
            data[:, i], columns[name], rtol=1e-8, atol=0.0, equal_nan=True
        ), name


def test_solve_in_process(tmp_path, capsys, reference):
    out, js = tmp_path / "r.csv", tmp_path / "s.json"
    rc = cli.main(["solve", *QUICK, "--out", str(out), "--json", str(js)])
    captured = capsys.readouterr()
    assert reference.status == "ok"
    assert rc == 0, captured.err
    assert captured.err == ""  # not a TTY: no progress line, and no warning

    header, data = read_csv(out)
    assert header == ",".join(COLUMNS)
    assert data.shape[1] == 9
    assert_matches(data, reference.columns("oscillator"))

    doc = json.loads(js.read_text())
    assert SUMMARY_KEYS <= set(doc)
    assert doc["load"] == "oscillator"
    assert doc["status"] == "ok"
    q0 = doc["inputs"]["vehicle"]["Q0"]
    assert q0 == 80e3
    assert doc["q_max_ratio"] == pytest.approx(data[:, 2].max() / q0, rel=1e-8)
    assert doc["q_min_ratio"] == pytest.approx(data[:, 2].min() / q0, rel=1e-8)
    assert doc["inputs"]["transition"] == {
        "p": 5.0,
        "lt": 0.1,
        "direction": "soft-to-stiff",
        "x_tc": 6.0,
        "profile": None,
        "shape": "sine-squared",
        "structure_length": 0.0,
        "slab_length": 0.0,
        "slab_p": None,
        "steps": 4,
    }
    assert doc["inputs"]["numerics"]["length"] == 40.0
    assert len(doc["contact_loss"]) == len(reference.summary["contact_loss"])

    line = captured.out.strip()
    assert "\n" not in line
    for part in ("status=ok", "q_max_ratio=", "q_min_ratio=", "contact_loss_events="):
        assert part in line
    assert "energy_difference=" in line and "elapsed=" in line
    assert str(out) in line and str(js) in line


def test_solve_constant_load(tmp_path, capsys, reference):
    out, js = tmp_path / "c.csv", tmp_path / "c.json"
    rc = cli.main(
        ["solve", *QUICK, "--load", "constant", "--out", str(out), "--json", str(js)]
    )
    assert rc == 0, capsys.readouterr().err
    header, data = read_csv(out)
    assert header == ",".join(COLUMNS)
    col = {name: data[:, i] for i, name in enumerate(COLUMNS)}
    assert np.all(col["Q"] == 80e3)
    assert np.array_equal(col["P"], col["P_const"])
    assert np.all(np.isnan(col["u"])) and np.all(np.isnan(col["u_dot"]))
    with open(out) as fh:
        fh.readline()
        assert ",nan," in fh.readline()
    assert_matches(data, reference.columns("constant"))
    assert json.loads(js.read_text())["load"] == "constant"


def test_solve_not_ok_exits_3_and_writes_outputs(tmp_path, capsys):
    out, js = tmp_path / "u.csv", tmp_path / "u.json"
    rc = cli.main(["solve", *SHORT, "--out", str(out), "--json", str(js), "--quiet"])
    captured = capsys.readouterr()
    assert rc == 3
    doc = json.loads(js.read_text())
    assert doc["status"] == "unsettled"
    assert "warning" in captured.err and doc["message"] in captured.err
    assert "status=unsettled" in captured.out
    _, data = read_csv(out)
    assert_matches(data, simulate(*_case(16.0)).columns())


def test_solve_subprocess_default_output(tmp_path, reference):
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "solve", *QUICK],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "status=ok" in proc.stdout and "result.csv" in proc.stdout
    header, data = read_csv(tmp_path / "result.csv")
    assert header == ",".join(COLUMNS)
    assert_matches(data, reference.columns("oscillator"))


@pytest.mark.parametrize(
    "args, name",
    [
        (["--p", "0.5"], "`--p` = 0.5 is outside its valid range [1, 100]"),
        (["--v-ratio", "-1"], "`--v-ratio` = -1.0 is outside its valid range (0, 3]"),
        (["--lt", "nan"], "`--lt` = nan m is outside its valid range [0, 100] m"),
        (["--mass", "0"], "`--mass` = 0.0 kg is outside its valid range (0, 100000]"),
        (["--q0", "-5"], "`--q0` = -5.0 N is outside its valid range"),
        (["--dx", "2"], "`--dx` = 2.0 m is outside its valid range [0.001, 1] m"),
        (["--f-max", "10"], "`--f-max` = 10.0 Hz is outside its valid range"),
        (["--lag-taper", "0.5"], "`--lag-taper` = 0.5 cycles must be 0 (no taper)"),
        (["--lag-taper", "-3"], "`--lag-taper` = -3.0 cycles is outside its valid"),
        (["--x-tc", "0.01", "--lt", "1"], "`--x-tc` = 0.01 m must exceed `--lt`/2"),
        (["--x-tc", "19", "--length", "10"], "`--length` = 10 m must exceed"),
        (["--direction", "sideways"], "--direction"),
        (["--load", "both"], "--load"),
        (["--p", "five"], "--p"),
        (["--x-tc", "somewhere"], "--x-tc"),
    ],
)
def test_solve_invalid_input_exits_2(tmp_path, capsys, args, name):
    out = tmp_path / "r.csv"
    rc = cli.main(["solve", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert name in err
    assert "error" in err and "Traceback" not in err
    assert not out.exists()


def test_invalid_parameter_message_format(capsys):
    assert cli.main(["solve", "--p", "0.5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("transzone: error: `--p` = 0.5 is outside its valid range")


def test_sweep_axis_error_names_the_option_and_the_axis_as_typed(tmp_path, capsys):
    """The user typed `--x mass=...`: the message says so, not the field `M`."""
    rc = cli.main(
        [
            "sweep",
            "--x",
            "mass=0:10:2",
            "--y",
            "p=1:2:2",
            "--out",
            str(tmp_path / "s.nc"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(
        "transzone: error: --x mass=0:10:2: value 0.0: `mass` = 0.0 kg is outside "
        "its valid range (0, 100000] kg."
    ), err
    assert not (tmp_path / "s.nc").exists()


def test_missing_output_directory_exits_2(tmp_path, capsys):
    rc = cli.main(["solve", "--out", str(tmp_path / "missing" / "r.csv")])
    assert rc == 2
    assert "does not exist" in capsys.readouterr().err


def test_invalid_input_subprocess_no_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "solve", "--v-ratio", "-1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("transzone: error: `--v-ratio`")
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "result.csv").exists()


def test_help_lists_commands_and_exit_codes(capsys):
    assert cli.main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "solve" in text and "exit codes" in text
    for code in ("0  ", "2  ", "3  "):
        assert code in text
    assert cli.main(["solve", "--help"]) == 0
    text = capsys.readouterr().out
    assert "exit codes" in text and "--x-tc" in text and "--load" in text
    for column in COLUMNS:
        assert column in text


def test_no_command_is_a_usage_error(capsys):
    assert cli.main([]) == 2
    assert "usage" in capsys.readouterr().err


def test_defaults_are_fig6_case(tmp_path, monkeypatch, capsys, reference):
    """`transzone solve` without options: Fig. 6 soft-to-stiff, x_tc = 19 m,
    automatic length, result.csv in the current directory."""
    calls = []

    def fake(self, case, progress=None, refine=0):
        assert refine == 0  # no refinement unless asked
        calls.append((case.track, case.transition, case.vehicle, case.numerics))
        return reference

    monkeypatch.setattr("cache.service.SolverService.solve", fake)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["solve"]) == 0
    track, transition, vehicle, numerics = calls[-1]
    assert track == Track()
    assert transition == Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
    assert vehicle == Vehicle(v_ratio=0.9, M=750.0, Q0=80e3)
    assert numerics == Numerics(dx=0.05, f_max=8000.0, length=None)
    assert (tmp_path / "result.csv").exists()
    assert "csv=result.csv" in capsys.readouterr().out

    assert cli.main(["solve", "--x-tc", "auto", "--length", "auto"]) == 0
    assert calls[-1][1].x_tc is None and calls[-1][3].length is None


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_line_only_on_a_tty(tmp_path, monkeypatch, capsys, reference):
    def fake(self, case, progress=None, refine=0):
        if progress is not None:
            for stage in ("green", "initial", "march"):
                for f in (0.0, 0.5, 0.5, 1.0):
                    progress(stage, f)
        return reference

    monkeypatch.setattr("cache.service.SolverService.solve", fake)
    out = str(tmp_path / "r.csv")
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert cli.main(["solve", "--out", out]) == 0
    text = tty.getvalue()
    for label in (
        "Green's function",
        "initial-condition response",
        "contact-force march",
    ):
        assert f"transzone: {label}" in text, text
    assert "%|" in text  # a tqdm bar per stage (its redraws are rate-limited)
    assert text.endswith("\r") and "\n" not in text  # line erased at the end

    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert cli.main(["solve", "--out", out, "--quiet"]) == 0
    assert tty.getvalue() == ""
    capsys.readouterr()


def test_jsonable_converts_numpy_and_non_finite():
    doc = outputs.jsonable(
        {
            "a": np.float64(1.5),
            "b": np.int64(3),
            "c": np.array([1.0, np.nan]),
            "d": (np.bool_(True), float("inf")),
            "e": {1: [np.float32(2.0)]},
        }
    )
    assert doc == {
        "a": 1.5,
        "b": 3,
        "c": [1.0, None],
        "d": [True, None],
        "e": {"1": [2.0]},
    }
    json.dumps(doc, allow_nan=False)


def test_import_does_not_load_gui_or_solver():
    code = (
        "import sys, app.cli; "
        "bad = [m for m in ('panel', 'bokeh', 'solver.simulate', 'numba') "
        "if m in sys.modules]; print(bad)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_cache_size_flags_set_each_layer(tmp_path, capsys):
    rc = cli.main(
        [
            "cache",
            "info",
            "--cache-dir",
            str(tmp_path / "c"),
            "--cache-size",
            "7",
            "--cache-results-size",
            "5",
        ]
    )
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["responses"]["size_limit_bytes"] == 7 * 2**20
    assert doc["results"]["size_limit_bytes"] == 5 * 2**20


@pytest.fixture
def serve_args(monkeypatch):
    """The options `transzone serve` hands to app.web.server.run (not started)."""
    import app.web.server

    for name in (
        "TRANSZONE_PORT",
        "TRANSZONE_ALLOW_WEBSOCKET_ORIGIN",
        "TRANSZONE_NUM_THREADS",
        "TRANSZONE_NUM_PROCS",
    ):
        monkeypatch.delenv(name, raising=False)
    seen = []
    monkeypatch.setattr(app.web.server, "run", lambda args: seen.append(args) or 0)
    return seen


def test_serve_defaults_without_environment(serve_args):
    assert cli.main(["serve"]) == 0
    (args,) = serve_args
    assert (args.port, args.num_procs, args.num_threads) == (5006, 1, None)
    assert args.allow_websocket_origin is None


def test_serve_settings_from_environment(serve_args, monkeypatch):
    monkeypatch.setenv("TRANSZONE_PORT", "7001")
    monkeypatch.setenv("TRANSZONE_ALLOW_WEBSOCKET_ORIGIN", "tz.example:80, *")
    monkeypatch.setenv("TRANSZONE_NUM_THREADS", "4")
    monkeypatch.setenv("TRANSZONE_NUM_PROCS", "2")
    assert cli.main(["serve"]) == 0
    (args,) = serve_args
    assert (args.port, args.num_procs, args.num_threads) == (7001, 2, 4)
    assert args.allow_websocket_origin == ["tz.example:80", "*"]


def test_serve_flags_win_over_environment(serve_args, monkeypatch):
    monkeypatch.setenv("TRANSZONE_PORT", "7001")
    monkeypatch.setenv("TRANSZONE_ALLOW_WEBSOCKET_ORIGIN", "tz.example:80")
    monkeypatch.setenv("TRANSZONE_NUM_PROCS", "2")
    argv = ["serve", "--port", "5006", "--num-procs", "1"]
    assert cli.main([*argv, "--allow-websocket-origin", "a:1"]) == 0
    (args,) = serve_args
    assert (args.port, args.num_procs) == (5006, 1)
    assert args.allow_websocket_origin == ["a:1"]


@pytest.mark.parametrize(
    "name, value",
    [
        ("TRANSZONE_PORT", "0"),
        ("TRANSZONE_NUM_PROCS", "two"),
        ("TRANSZONE_NUM_THREADS", "0"),
    ],
)
def test_serve_invalid_environment_names_the_variable(
    serve_args, monkeypatch, capsys, name, value
):
    monkeypatch.setenv(name, value)
    assert cli.main(["serve"]) == exits.EXIT_INVALID
    assert name in capsys.readouterr().err
    assert serve_args == []


COACH = ["--p", "3", "--length", "60"]


def test_solve_with_a_preset_vehicle(tmp_path, capsys):
    """--vehicle coach: the CSV keeps its columns and adds the bogie's and the
    body's; they are the API's run of the preset (Q0 = its weight, 90.74 kN).
    p = 3 and 60 m: the coach's 1500 kg wheel settles there ('ok')."""
    from solver.presets import PRESETS

    out, js = tmp_path / "r.csv", tmp_path / "s.json"
    rc = cli.main(
        [
            "solve",
            *QUICK,
            *COACH,
            "--vehicle",
            "coach",
            "--out",
            str(out),
            "--json",
            str(js),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    header, data = read_csv(out)
    extra = ["u_bogie", "a_bogie", "u_body", "a_body"]
    assert header.split(",") == COLUMNS + extra
    track, transition, _, numerics = _case(60.0)
    veh = PRESETS["coach"].vehicle
    ref = simulate(track, replace(transition, p=3.0), veh, numerics)
    assert ref.status == "ok", ref.message
    cols = ref.columns()
    for i, name in enumerate(COLUMNS + extra):
        assert np.allclose(data[:, i], cols[name], rtol=1e-8, atol=1e-14), name
    doc = json.loads(js.read_text())
    assert doc["inputs"]["vehicle"]["Q0"] == pytest.approx(9.81 * 9250.0)
    assert doc["vehicle"]["dofs"] == ["wheel", "bogie", "body"]
    assert doc["vehicle"]["acceleration_max"]["body"] == pytest.approx(
        np.abs(cols["a_body"]).max(), rel=1e-12
    )
    # --mass overrides the preset's wheel
    rc = cli.main(
        [
            "solve",
            *QUICK,
            "--vehicle",
            "coach",
            "--mass",
            "900",
            "--json",
            str(js),
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    assert json.loads(js.read_text())["inputs"]["vehicle"]["M"] == 900.0


def test_vehicle_file_is_read_and_checked(tmp_path, capsys):
    """A JSON vehicle equals the same Vehicle built in Python (Q0 defaults to the
    masses' weight); a bad file exits 2 naming the file and the key."""
    good = tmp_path / "mine.json"
    good.write_text(
        json.dumps(
            {
                "name": "mine",
                "M": 900,
                "m_bogie": 875,
                "k_primary": 1.2e6,
                "c_primary": 1e4,
            }
        )
    )
    out, js = tmp_path / "r.csv", tmp_path / "s.json"
    assert (
        cli.main(
            [
                "solve",
                *QUICK,
                "--vehicle",
                str(good),
                "--out",
                str(out),
                "--json",
                str(js),
            ]
        )
        == 0
    )
    doc = json.loads(js.read_text())
    assert doc["inputs"]["vehicle"]["Q0"] == pytest.approx(9.81 * 1775.0)
    assert read_csv(out)[0].split(",")[-2:] == ["u_bogie", "a_bogie"]
    capsys.readouterr()
    cases = {
        '{"M": 900, "mass": 3}': "unknown key 'mass'",
        '{"M": "heavy"}': "'M' must be a number",
        '{"m_bogie": 875}': "`k_primary` must be > 0 N/m",
        '{"M": -5}': "`M` = -5.0 kg is outside its valid range",
        "[1, 2]": "must hold one JSON object",
        '{"M": 900,': "is not valid JSON",
    }
    for text, message in cases.items():
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        rc = cli.main(["solve", *QUICK, "--vehicle", str(bad), "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2, text
        assert message in err and str(bad) in err, (text, err)
    rc = cli.main(["solve", "--vehicle", "tram", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "`--vehicle` = 'tram' is not a preset" in err
    assert "coach" in err and "high-speed" in err
