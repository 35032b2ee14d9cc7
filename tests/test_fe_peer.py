"""The finite-element peer (benchmarks/fe_peer.py) against independent references.

Low resolution throughout (h = 0.1 m, dt = 0.25 ms unless stated), so that the file
runs in seconds. Sign convention: w and u positive upward, Q >= 0 pushes down.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from solver.params import Numerics, Track, Transition, Vehicle
from solver.simulate import simulate

PEER_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "fe_peer.py"
TRACK, VEHICLE = Track(), Vehicle()
FIG6 = Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
SEPARATION = Transition(p=10.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
LOW = Numerics(dx=0.1, f_max=2000.0, length=40.0)  # transzone at low resolution
H, DT = LOW.dx, LOW.dt  # the FE peer at the matching resolution
X_END = 30.0


def load_peer():
    """benchmarks/ is not a package: load the peer by path."""
    spec = importlib.util.spec_from_file_location("fe_peer", PEER_PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


fe = load_peer()


def fourier_steady_state(xi, EI, rho, k, c, v, Q0):
    """W(xi) [m] of a load Q0 moving at v on a homogeneous beam, by Fourier integral.

    W = -(Q0/2 pi) int e^{i kappa xi} / (EI kappa^4 - rho v^2 kappa^2 + k - i c v
    kappa) dkappa; the integrand's real part is even in kappa, so twice the
    trapezoid on [0, 300] 1/m (tail < 1e-7 of W) converges spectrally.
    """
    kappa = np.linspace(0.0, 300.0, 600_001)
    D = EI * kappa**4 - rho * v**2 * kappa**2 + k - 1j * c * v * kappa
    out = []
    for x in np.atleast_1d(xi):
        f = (np.exp(1j * kappa * x) / D).real
        out.append(-Q0 / np.pi * np.trapezoid(f, kappa))
    return np.array(out)


def soft_side():
    k = TRACK.k_soft
    c = 2.0 * TRACK.zeta * np.sqrt(TRACK.rho * k)
    v = VEHICLE.v_ratio * (4.0 * TRACK.EI * k / TRACK.rho**2) ** 0.25
    return TRACK.EI, TRACK.rho, k, c, v


@pytest.fixture(scope="module")
def homogeneous():
    """p = 1: the oscillator must stay in its steady state."""
    return fe.fe_run(
        TRACK, Transition(p=1.0, lt=0.1, x_tc=10.0), VEHICLE, H, DT, x_end=15.0
    )


@pytest.fixture(scope="module")
def fig6_fe():
    return fe.fe_run(TRACK, FIG6, VEHICLE, H, DT, x_end=X_END)


@pytest.fixture(scope="module")
def fig6_transzone():
    return simulate(TRACK, FIG6, VEHICLE, LOW)


@pytest.fixture(scope="module")
def separation_fe():
    return fe.fe_run(TRACK, SEPARATION, VEHICLE, H, DT, x_end=X_END)


@pytest.fixture(scope="module")
def separation_transzone():
    return simulate(TRACK, SEPARATION, VEHICLE, LOW)


def test_initial_eigenfield_matches_fourier_integral():
    """The peer's analytical steady state (its initial condition) vs a quadrature."""
    EI, rho, k, c, v = soft_side()
    xi = np.array([-3.0, -1.0, -0.2, 0.0, 0.5, 2.0])
    W = fe.steady_state(xi, EI, rho, k, c, v, VEHICLE.Q0)[0]
    ref = fourier_steady_state(xi, EI, rho, k, c, v, VEHICLE.Q0)
    # measured 6e-8 of |W(0)| (the trapezoid); the mirrored field, i.e. a wrong sign
    # of the c v term, is off by 1.1
    np.testing.assert_allclose(W, ref, rtol=0, atol=1e-6 * abs(ref[3]))


def test_homogeneous_track_keeps_steady_contact_force(homogeneous):
    q = homogeneous["Q"] / VEHICLE.Q0
    assert homogeneous["x"][0] == pytest.approx(0.0, abs=DT * homogeneous["v"])
    assert homogeneous["x"][-1] == pytest.approx(15.0, abs=DT * homogeneous["v"])
    # measured 5.2e-4 (the node-crossing ripple of the Hermite mesh, 1.4e-4 at
    # h/2, dt/2); without the run-in the start transient alone is 3.9e-3
    assert np.max(np.abs(q - 1.0)) < 1e-3


def test_homogeneous_deflection_matches_fourier_integral(homogeneous):
    """The beam under the wheel is the steady-state W(0) of the continuous model."""
    EI, rho, k, c, v = soft_side()
    w_ref = fourier_steady_state(0.0, EI, rho, k, c, v, VEHICLE.Q0)[0]
    assert homogeneous["v"] == pytest.approx(v, rel=1e-12)
    # measured 1.2e-3 at h = 0.1 m (the discrete steady state), 3.0e-4 at h/2
    assert np.max(np.abs(homogeneous["w"] / w_ref - 1.0)) < 2.5e-3
    assert w_ref < 0  # the load pushes the beam down


def test_contact_law_holds_with_contact_loss(separation_fe):
    """Q = C_H (w - u)^(3/2) when w > u; Q = 0 exactly when w <= u (Eq. 3)."""
    Q, w, u = separation_fe["Q"], separation_fe["w"], separation_fe["u"]
    on = Q > 0
    assert 0 < np.count_nonzero(~on) < on.size  # the wheel does lose contact
    np.testing.assert_allclose(
        (Q[on] / VEHICLE.C_H) ** (2.0 / 3.0), w[on] - u[on], rtol=1e-9, atol=1e-15
    )
    assert np.all(w[~on] - u[~on] <= 1e-15)
    # back in contact for good (measured: last loss at 25.4 m)
    assert np.all(on[separation_fe["x"] > 27.0])


def test_contact_loss_agrees_with_transzone(separation_fe, separation_transzone):
    """p = 10 (Section 3.3.1 of the paper): where and how long the wheel flies."""
    tz = separation_transzone
    fe_off, tz_off = separation_fe["Q"] == 0, tz.Q == 0
    step_fe = separation_fe["x"][1] - separation_fe["x"][0]
    step_tz = tz.x[1] - tz.x[0]
    # measured: first loss at 20.04 m (FE) and 19.99 m (transzone), 19.97 m for the
    # FE at h/4, dt/4; lost over 2.99 m, 3.08 m and 3.20 m of travel in total
    assert separation_fe["x"][fe_off][0] == pytest.approx(tz.x[tz_off][0], abs=0.15)
    assert fe_off.sum() * step_fe == pytest.approx(tz_off.sum() * step_tz, abs=0.3)


def test_peer_agrees_with_transzone_on_fig6(fig6_fe, fig6_transzone):
    tz, Q0 = fig6_transzone, VEHICLE.Q0
    assert fig6_fe["v"] == pytest.approx(tz.summary["v"], rel=1e-12)
    fe_max, tz_max = fig6_fe["Q"].max() / Q0, tz.Q.max() / Q0
    # measured 2.702 (FE) vs 2.673 (transzone): 1.1 %. Against the converged FE
    # value 2.658 (h = 0.0125 m, dt = 31 us) the FE run is 1.7 % high and
    # transzone 0.6 %, so their difference is bounded by about 2.3 %.
    assert fe_max == pytest.approx(tz_max, rel=0.025)
    # both put the peak just behind the transition centre (measured 19.10 m, 19.11 m)
    x_fe, x_tz = fig6_fe["x"][fig6_fe["Q"].argmax()], tz.x[tz.Q.argmax()]
    assert x_fe == pytest.approx(x_tz, abs=0.2)
    assert 19.0 < x_fe < 19.5
    # nearly lost contact in both (measured min Q/Q0 1.3e-3 and 3.2e-4)
    assert fig6_fe["Q"].min() / Q0 < 0.02
    assert tz.Q.min() / Q0 < 0.02
    # histories: measured RMS 1.09e-2 Q0 over [0, 30] m; vs the converged FE, the FE
    # run differs by 0.9e-2 and transzone by 0.85e-2 at this resolution
    rms = fe.rms_difference(fig6_fe["x"], fig6_fe["Q"], tz.x, tz.Q, Q0, 0.0, X_END)
    assert rms < 0.02


def test_peer_converges_at_second_order():
    """Halving h and dt together: Q_max/Q0 differences fall by about 2^2."""
    track, transition, vehicle = fe.fig6_case()
    levels = [(0.2 / 2**i, 5e-4 / 2**i) for i in range(4)]
    qmax = [
        fe.fe_run(track, transition, vehicle, h, dt, x_end=22.0)["Q"].max() / vehicle.Q0
        for h, dt in levels
    ]
    change = np.abs(np.diff(qmax))
    orders = np.log2(change[:-1] / change[1:])
    # measured changes 0.211, 0.035, 0.0062 and orders 2.58, 2.52: Newmark's
    # trapezoidal rule and the Hermite mesh are second order; the sampled peak of a
    # sharp event converges a bit faster before the asymptotic range
    assert np.all(np.abs(orders - 2.0) < 0.75)
    assert change[-1] < 1e-2
