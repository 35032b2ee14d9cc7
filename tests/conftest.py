"""Shared cases. Table 1 parameters; reduced resolution keeps the default run fast."""

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from solver.params import Numerics, Track, Transition, Vehicle
from solver.simulate import simulate

TRACK = Track()
BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(name: str):
    """A module of benchmarks/ (not a package: loaded by its path), e.g. the FE
    peer 'fe_peer' or the linear reference 'receptance'."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


EI = TRACK.EI
RHO = TRACK.rho / EI
K_SOFT = TRACK.k_soft / EI
C_SOFT = float(TRACK.damping(TRACK.k_soft)) / EI
Q0 = 80e3
# Quick resolution for the default suite (paper resolution runs are marked slow).
QUICK = Numerics(dx=0.1, f_max=2000.0)
# a coach-like share over one wheel with a damped primary (the `coach` preset
# has ROSE's 250 N s/m): the sprung vehicle of tests/test_vehicles.py and of the
# FE peer's tests
SPRUNG = dict(
    m_bogie=1500.0,
    k_primary=4.8e6,
    c_primary=2.5e4,
    m_body=6250.0,
    k_secondary=1.35e6,
    c_secondary=3.2e4,
)

# The browser the tests use: Debian's, or where $TRANSZONE_CHROMIUM and
# $TRANSZONE_CHROMEDRIVER point (as for `transzone export`). CI points them at a
# missing path in one run to prove that the suite passes on a machine without it.
CHROMIUM = os.environ.get("TRANSZONE_CHROMIUM") or "/usr/bin/chromium"
CHROMEDRIVER = os.environ.get("TRANSZONE_CHROMEDRIVER") or "/usr/bin/chromedriver"
HAVE_CHROMIUM = os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)
HAVE_BROWSER = HAVE_CHROMIUM and os.path.isfile(CHROMEDRIVER)


@pytest.fixture(scope="session")
def homogeneous_quick():
    """p = 1: a homogeneous track, where the oscillator must stay in steady state."""
    return simulate(
        TRACK,
        Transition(p=1.0, lt=0.1, x_tc=10.0),
        Vehicle(v_ratio=0.9),
        Numerics(dx=0.05, f_max=4000.0, length=25.0, substeps=2),
    )


def path_geometry(op, f_max=800.0, ratio=0.9):
    """(PathGeometry, FrequencyGrid) of a wheel at ratio * c_ph,min of the soft side
    crossing the operator's domain, dt = 1/(4 f_max), the lag cut of the soft side."""
    from solver.dispersion import c_ph_min
    from solver.green import PathGeometry, lag_cut
    from solver.inversion import FrequencyGrid

    v = ratio * c_ph_min(EI, TRACK.rho, TRACK.k_soft)
    dt = 0.5 / (2 * f_max)
    nt = int((op.n - 1) * op.h / (v * dt)) - 1
    M = min(lag_cut(RHO, C_SOFT, K_SOFT, v, dt, f_max, 2.0, 3e-4), nt)
    geom = PathGeometry(h=op.h, v=v, dt=dt, n_steps=nt, n_lags=M, n_nodes=op.n)
    return geom, FrequencyGrid.for_span(f_max, M * dt, 2.5, 2.0)


def rel_err(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)) / np.max(np.abs(b))


@pytest.fixture(autouse=True)
def _private_cache_dir(tmp_path_factory, monkeypatch):
    """Never touch the user's cache: every test session gets its own directory."""
    monkeypatch.setenv(
        "TRANSZONE_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache")
    )
