"""Tracks beyond the paper's single transition (issue 15, part 1): the shapes of
`Transition` (a linear ramp, a structure with two changes, approach slabs) and a
user's stiffness profile, in the solver, the command line and the sweeps.

Checked against: values of k(x) written out from the definitions, exact
identities (a slab as stiff as a side is no slab), the paper's transition sampled
as a profile (1e-6 Q0), a long structure as two independent transitions, and the
FE peer with the same foundation. Low resolution unless marked slow.
"""

import json

import numpy as np
import pytest

from app import cli
from cache.service import Case, SolverService, result_key
from cache.sweep import sweep
from solver.foundation import make_foundation
from solver.params import Numerics, ParameterError, Track, Transition, Vehicle
from solver.simulate import simulate
from test_fe_peer import fe

TRACK, VEHICLE = Track(), Vehicle()
KS, KT = TRACK.k_soft, 5.0 * TRACK.k_soft
LOW = Numerics(dx=0.1, f_max=2000.0)
LOW40 = Numerics(dx=0.1, f_max=2000.0, length=40.0)


def sine_step(xi):
    """Eq. (35)'s step from 0 to 1 over xi in [-1/2, 1/2]."""
    return np.sin((np.clip(xi, -0.5, 0.5) + 0.5) * np.pi / 2) ** 2


# ------------------------------------------------------------------ k(x)


def test_foundation_of_each_shape_written_out():
    """k(x) at chosen points, from the levels and the step of each change."""
    k_b = np.sqrt(5.0) * KS  # the slab's default: sqrt(p) k_soft
    cases = {
        # (transition, x_tc): {x: k}
        (Transition(lt=2.0, shape="linear"), 10.0): {
            8.9: KS,
            9.5: KS + (KT - KS) * 0.25,
            10.0: 0.5 * (KS + KT),
            11.1: KT,
        },
        (Transition(lt=2.0, structure_length=20.0), 10.0): {
            9.0: KS,
            10.5: KS + (KT - KS) * sine_step(0.25),
            20.0: KT,
            30.5: KT + (KS - KT) * sine_step(0.25),
            31.5: KS,
        },
        (Transition(lt=1.0, slab_length=4.0, structure_length=10.0), 5.0): {
            4.0: KS,
            7.0: k_b,
            9.25: k_b + (KT - k_b) * sine_step(0.25),
            14.0: KT,
            21.0: k_b,
            23.5: KS,
        },
        (
            Transition(lt=0.0, slab_length=3.0, slab_p=2.0, direction="stiff-to-soft"),
            5.0,
        ): {
            4.99: KT,
            5.01: 2.0 * KS,
            7.99: 2.0 * KS,
            8.01: KS,
        },
    }
    for (tr, x_tc), points in cases.items():
        found = make_foundation(TRACK, tr, x_tc)
        x = np.array(list(points))
        np.testing.assert_allclose(found.k(x), list(points.values()), rtol=1e-14)
    stairs = make_foundation(TRACK, Transition(lt=4.0, shape="steps", steps=4), 10.0)
    np.testing.assert_allclose(  # jumps at 8.5, 9.5, 10.5, 11.5 m
        stairs.k([8.4, 8.6, 9.6, 10.6, 11.6]),
        [KS, KS + (KT - KS) / 4, KS + (KT - KS) / 2, KS + 3 * (KT - KS) / 4, KT],
        rtol=1e-14,
    )
    assert stairs.breakpoints == (8.5, 9.5, 10.5, 11.5)
    bridge = make_foundation(TRACK, Transition(lt=1.0, structure_length=20.0), 10.0)
    assert (bridge.k_left, bridge.k_right) == (KS, KS)
    assert bridge.breakpoints == (9.5, 10.5, 29.5, 30.5)


def test_shapes_are_validated_and_keep_the_papers_keys():
    with pytest.raises(ParameterError, match="`structure_length` = 0.5 m must be 0 or"):
        Transition(lt=1.0, structure_length=0.5)
    with pytest.raises(ParameterError) as err:
        Transition(shape="cubic")
    assert err.value.field == "shape"
    with pytest.raises(ParameterError, match=r"`slab_p` = 7.0 is outside .*\[1, 5\]"):
        Transition(slab_length=2.0, slab_p=7.0)
    paper = Case(transition=Transition(x_tc=19.0))
    assert set(paper.canonical()["transition"]) == {
        "p",
        "lt",
        "direction",
        "x_tc",
        "profile",
    }
    keys = {
        result_key(Case(transition=Transition(x_tc=19.0, **kw)))
        for kw in (
            {},
            {"shape": "linear"},
            {"structure_length": 20.0},
            {"slab_length": 3.0},
            {"slab_length": 3.0, "slab_p": 2.0},
        )
    }
    assert len(keys) == 5
    # the default slab stiffness and its value spelled out are one case
    assert result_key(
        Case(transition=Transition(x_tc=19.0, slab_length=3.0, slab_p=np.sqrt(5.0)))
    ) == result_key(Case(transition=Transition(x_tc=19.0, slab_length=3.0)))


# ------------------------------------------------------------------ the physics


def test_a_slab_as_stiff_as_a_side_is_no_slab():
    """slab_p = 1: the soft side runs on for slab_length, so the case is the
    paper's transition slab_length later (measured bit for bit); slab_p = p: the
    stiff side starts at the first change (measured 2e-14 Q0)."""
    tr = dict(lt=1.0)
    later = simulate(TRACK, Transition(x_tc=24.0, **tr), VEHICLE, LOW)
    slab = simulate(
        TRACK, Transition(x_tc=19.0, slab_length=5.0, slab_p=1.0, **tr), VEHICLE, LOW
    )
    assert slab.summary["length"] == later.summary["length"]
    assert np.abs(slab.Q - later.Q).max() <= 1e-12 * VEHICLE.Q0
    same = Numerics(dx=0.1, f_max=2000.0, length=later.summary["length"])
    plain = simulate(TRACK, Transition(x_tc=19.0, **tr), VEHICLE, same)
    stiff = simulate(
        TRACK, Transition(x_tc=19.0, slab_length=5.0, slab_p=5.0, **tr), VEHICLE, same
    )
    assert np.abs(stiff.Q - plain.Q).max() <= 1e-12 * VEHICLE.Q0


def test_a_profile_sampling_the_papers_transition_gives_the_papers_results():
    """Fig. 6's sine-squared transition sampled at 1001 points (at chainage
    1000 m: a profile is placed at x_tc whatever its x) gives the same contact
    force to 1e-6 Q0 (measured 3.5e-8 Q0: the linear interpolation's error)."""
    lt = 0.1
    xs = np.linspace(-lt / 2, lt / 2, 1001)
    ks = KS + (KT - KS) * sine_step(xs / lt)
    paper = simulate(TRACK, Transition(x_tc=19.0), VEHICLE, LOW40)
    prof = Transition(profile=(xs + 1000.0, ks), x_tc=19.0 - lt / 2)
    res = simulate(TRACK, prof, VEHICLE, LOW40)
    assert res.summary["x_tc"] == pytest.approx(19.0 - lt / 2, abs=1e-12)
    assert np.abs(res.Q - paper.Q).max() <= 1e-6 * VEHICLE.Q0


def test_a_profiles_own_damping_replaces_the_tracks_everywhere():
    """A profile with a zeta per sample: zeta = Track.zeta is the profile
    without it (bit for bit); zeta = 0.1 everywhere on a track of zeta 0.25 is
    the track of zeta 0.1 (measured bit for bit): the sides' damping (the
    eigenfield, the exact ends, the lag cut) is the profile's too. A lightly
    damped structure (zeta 0.05) rings more: a larger Q_max."""
    veh = Vehicle(v_ratio=0.7)
    xs, ks = (0.0, 0.5, 4.5, 5.0), (KS, 4 * KS, 4 * KS, KS)

    def run(track, *zeta):
        tr = Transition(profile=(xs, ks, *zeta), x_tc=19.0)
        return simulate(track, tr, veh, LOW40)

    plain = run(TRACK)
    same = run(TRACK, (0.25,) * 4)
    assert np.array_equal(same.Q, plain.Q)
    low = run(TRACK, (0.1,) * 4)
    low_track = run(Track(zeta=0.1))
    assert np.abs(low.Q - low_track.Q).max() <= 1e-12 * veh.Q0
    assert np.abs(low.Q - plain.Q).max() > 1e-2 * veh.Q0  # the damping matters
    ringing = run(TRACK, (0.25, 0.05, 0.05, 0.25))
    assert ringing.Q.max() > plain.Q.max()


def test_a_long_bridge_is_two_independent_transitions():
    """A 60 m structure at 0.5 c_ph,min: over its first change the force is the
    single soft-to-stiff transition's (measured 4.6e-7 Q0), and within 5 m of its
    second change the single stiff-to-soft transition's shifted by 60 m
    (measured 3.9e-4 Q0: that run's start from its steady state, the low
    resolution's floor); Q_max there within 0.1 % (measured 0.02 %)."""
    veh = Vehicle(v_ratio=0.5)
    bridge = simulate(
        TRACK, Transition(x_tc=19.0, lt=1.0, structure_length=60.0), veh, LOW
    )
    first = simulate(TRACK, Transition(x_tc=19.0, lt=1.0), veh, LOW)
    second = simulate(
        TRACK, Transition(x_tc=19.0, lt=1.0, direction="stiff-to-soft"), veh, LOW
    )
    assert bridge.status == "ok"
    assert bridge.summary["length"] > 19.0 + 60.0 + 10.0  # behind the last change
    n = min(first.Q.size, bridge.Q.size)
    before = bridge.x[:n] < 19.0 + 60.0 - 10.0
    assert np.abs(bridge.Q[:n] - first.Q[:n])[before].max() <= 1e-5 * veh.Q0
    x2 = bridge.x - 60.0
    near = np.abs(x2 - 19.0) < 5.0
    q2 = np.interp(x2[near], second.x, second.Q)
    assert np.abs(bridge.Q[near] - q2).max() <= 1e-3 * veh.Q0
    assert bridge.Q[near].max() == pytest.approx(second.Q.max(), rel=1e-3)


def test_a_linear_ramp_tends_to_the_jump():
    """Q_max/Q0 of a linear ramp over lt -> 0 approaches the jump's, the
    distance shrinking with lt (measured 0.335, 0.123, 0.020 Q0 at lt 0.8,
    0.4, 0.1 m)."""
    jump = simulate(TRACK, Transition(x_tc=19.0, lt=0.0), VEHICLE, LOW40)
    gaps = []
    for lt in (0.8, 0.4, 0.1):
        ramp = simulate(
            TRACK, Transition(x_tc=19.0, lt=lt, shape="linear"), VEHICLE, LOW40
        )
        gaps.append(abs(ramp.Q.max() - jump.Q.max()) / VEHICLE.Q0)
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.1 * gaps[0]


def test_a_staircase_tends_to_the_linear_ramp_and_one_step_is_the_jump():
    """A graded transition of n equal jumps over lt = 4 m at 0.5 c_ph,min: its
    Q_max/Q0 approaches the linear ramp's as n grows (measured gaps 0.203,
    0.044, 0.0039, 0.0013 Q0 for n = 2, 4, 8, 16; the FE peer's 0.202, 0.045,
    0.0047, 0.0013); one step is the jump at the centre, bit for bit."""
    veh = Vehicle(v_ratio=0.5)
    ramp = simulate(TRACK, Transition(x_tc=19.0, lt=4.0, shape="linear"), veh, LOW40)
    gaps = []
    for n in (2, 4, 8, 16):
        tr = Transition(x_tc=19.0, lt=4.0, shape="steps", steps=n)
        gaps.append(
            abs(simulate(TRACK, tr, veh, LOW40).Q.max() - ramp.Q.max()) / veh.Q0
        )
    assert np.all(np.diff(gaps) < 0)
    assert gaps[-1] < 0.25 * gaps[0]
    one = Transition(x_tc=19.0, lt=4.0, shape="steps", steps=1)
    jump = Transition(x_tc=19.0, lt=0.0)
    a, b = (simulate(TRACK, tr, veh, LOW40) for tr in (one, jump))
    assert np.array_equal(a.Q, b.Q)


def test_the_domain_follows_the_track():
    """An automatic x_tc puts a bridge's first change where the eigenfield has
    decayed (as for the paper's transition), and the automatic length runs on
    behind its last change; a profile is placed at an automatic x_tc too."""
    veh = Vehicle(v_ratio=0.5)
    single = simulate(TRACK, Transition(lt=1.0), veh, LOW)
    bridge = simulate(TRACK, Transition(lt=1.0, structure_length=15.0), veh, LOW)
    assert bridge.summary["x_tc"] == pytest.approx(single.summary["x_tc"], rel=1e-12)
    end = bridge.summary["x_tc"] + 15.0 + 0.5
    assert bridge.summary["length"] >= end + 10.0
    prof = Transition(profile=((300.0, 301.0, 316.0, 317.0), (KS, KT, KT, KS)))
    res = simulate(TRACK, prof, veh, LOW)
    assert res.summary["x_tc"] == pytest.approx(single.summary["x_tc"] - 0.5, rel=1e-12)


PEER_CASES = {
    # name: (transition, v_ratio)
    "bridge 10 m, lt 0.1 m, 0.9 c": (
        Transition(lt=0.1, x_tc=19.0, structure_length=10.0),
        0.9,
    ),
    "bridge 10 m with 3 m slabs, lt 0.5 m, 0.5 c": (
        Transition(lt=0.5, x_tc=19.0, structure_length=10.0, slab_length=3.0),
        0.5,
    ),
    "soft spot 6 m in a stiff track, 0.9 c": (
        Transition(lt=0.1, x_tc=19.0, structure_length=6.0, direction="stiff-to-soft"),
        0.9,
    ),
    "culvert as a profile, 0.7 c": (
        Transition(profile=((0, 0.5, 4.5, 5.0), (KS, 4 * KS, 4 * KS, KS)), x_tc=19.0),
        0.7,
    ),
    "culvert with its own damping (zeta 0.05 on it), 0.7 c": (
        Transition(
            profile=(
                (0, 0.5, 4.5, 5.0),
                (KS, 4 * KS, 4 * KS, KS),
                (0.25, 0.05, 0.05, 0.25),
            ),
            x_tc=19.0,
        ),
        0.7,
    ),
}


def against_the_peer(name, numerics, h, dt):
    """(Q_max/Q0 of transzone and of the FE peer, max |dQ|/Q0 over [0, 40] m)."""
    tr, v_ratio = PEER_CASES[name]
    veh = Vehicle(v_ratio=v_ratio)
    tz = simulate(TRACK, tr, veh, numerics)
    peer = fe.fe_run(TRACK, tr, veh, h, dt, x_end=40.0)
    sel = tz.x <= 40.0
    q_fe = np.interp(tz.x[sel], peer["x"], peer["Q"])
    worst = np.abs(q_fe - tz.Q[sel]).max() / veh.Q0
    return tz.Q.max() / veh.Q0, peer["Q"].max() / veh.Q0, worst


@pytest.mark.parametrize(
    "name",
    ["bridge 10 m with 3 m slabs, lt 0.5 m, 0.5 c", "culvert as a profile, 0.7 c"],
)
def test_tracks_agree_with_the_fe_peer_at_low_resolution(name):
    """Two tracks that keep contact, at dx = h = 0.1 m, dt 0.25 ms: Q_max/Q0
    within 0.5 % (measured 0.22 %, 0.02 %), Q within 3 % of Q0 (measured 2.0 %,
    1.8 %: both methods' discretisation at this resolution)."""
    q_tz, q_fe, worst = against_the_peer(
        name, Numerics(dx=0.1, f_max=2000.0, length=45.0), 0.1, 2.5e-4
    )
    assert q_tz == pytest.approx(q_fe, rel=5e-3)
    assert worst <= 0.03


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PEER_CASES))
def test_tracks_at_paper_resolution_match_the_converged_peer(name):
    """The tracks issue's criteria, transzone at the paper's resolution against
    the FE peer at h 12.5 mm, dt 31.25 us: Q_max/Q0 within 1 % (measured 0.10 %,
    0.04 %, 0.05 %, 0.04 %, 0.12 %) and Q within 2 % of Q0 pointwise (measured
    0.36 %, 0.11 %, 0.37 %, 0.12 %, 0.20 %), two of them with a brief loss of
    contact."""
    q_tz, q_fe, worst = against_the_peer(name, Numerics(length=45.0), 0.0125, 3.125e-5)
    assert q_tz == pytest.approx(q_fe, rel=0.01)
    assert worst <= 0.02


# ------------------------------------------------------------------ the product


def test_sweep_over_the_structure_length_equals_direct_runs(tmp_path):
    service = SolverService(tmp_path / "cache")
    base = Case(transition=Transition(x_tc=19.0, lt=1.0), numerics=LOW40)
    ds = sweep(
        base, {"structure-length": [0.0, 8.0]}, executor="serial", service=service
    )
    assert ds["structure_length"].attrs["units"] == "m"
    for length in (0.0, 8.0):
        tr = Transition(x_tc=19.0, lt=1.0, structure_length=length)
        direct = simulate(TRACK, tr, VEHICLE, LOW40)
        got = float(ds["q_max_ratio"].sel(structure_length=length))
        assert got == pytest.approx(direct.summary["q_max_ratio"], rel=1e-12)


QUICK = ["--dx", "0.1", "--f-max", "2000", "--no-cache", "--quiet"]


def test_cli_bridge_and_profile(tmp_path):
    js = tmp_path / "b.json"
    rc = cli.main(
        [
            "solve",
            *QUICK,
            "--v-ratio",
            "0.5",
            "--track",
            "bridge",
            "--lt",
            "1",
            "--slab-length",
            "3",
            "--out",
            str(tmp_path / "b.csv"),
            "--json",
            str(js),
        ]
    )
    assert rc == 0
    doc = json.loads(js.read_text())
    tr = doc["inputs"]["transition"]
    assert (tr["structure_length"], tr["slab_length"]) == (20.0, 3.0)
    assert doc["length"] > 19.0 + 3.0 + 20.0 + 3.0 + 10.0
    direct = simulate(
        TRACK,
        Transition(x_tc=19.0, lt=1.0, structure_length=20.0, slab_length=3.0),
        Vehicle(v_ratio=0.5),
        LOW,
    )
    assert doc["q_max_ratio"] == pytest.approx(direct.summary["q_max_ratio"], rel=1e-12)
    prof = tmp_path / "k.csv"
    prof.write_text(
        "# a culvert\nx,k\n500,83.33e6\n501,416.65e6\n506,416.65e6\n507,83.33e6\n"
    )
    rc = cli.main(
        [
            "solve",
            *QUICK,
            "--v-ratio",
            "0.5",
            "--profile",
            str(prof),
            "--out",
            str(tmp_path / "p.csv"),
            "--json",
            str(js),
        ]
    )
    assert rc == 0
    doc = json.loads(js.read_text())
    assert doc["inputs"]["transition"]["profile"] == str(prof)
    assert doc["x_tc"] == 19.0 and doc["length"] > 19.0 + 7.0 + 10.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x,k\n0,1e8\n1,-5\n", r"row 3, column 'k': -5 N/m\^2 must be > 0"),
        ("x,k\n0,1e8\n0,2e8\n", r"row 3, column 'x': 0 m does not increase"),
        ("x,stiffness\n0,1e8\n", r"row 1: no column 'k'"),
        ("x,k\n0,1e8\n1,nan\n", r"row 3, column 'k': 'nan' is not finite"),
        ("x,k\n0,1e8\n", r"1 data rows; it needs at least 2"),
        ("x,k,zeta\n0,1e8,0.2\n1,2e8,1.5\n", r"row 3, column 'zeta': 1.5 is outside"),
    ],
)
def test_cli_names_the_file_row_and_column_of_a_bad_stiffness_profile(
    tmp_path, capsys, text, message
):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    cache = tmp_path / "cache"
    rc = cli.main(
        [
            "solve",
            "--dx",
            "0.1",
            "--f-max",
            "2000",
            "--cache-dir",
            str(cache),
            "--profile",
            str(path),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2
    assert "stiffness profile file" in err and str(path) in err
    assert __import__("re").search(message, err), err
    assert not (tmp_path / "o").exists()
    assert not cache.exists()  # nothing computed, nothing cached


def test_cli_profile_and_bridge_are_one_or_the_other(tmp_path, capsys):
    prof = tmp_path / "k.csv"
    prof.write_text("x,k\n0,1e8\n1,2e8\n")
    out = str(tmp_path / "o")
    rc = cli.main(
        ["solve", *QUICK, "--track", "bridge", "--profile", str(prof), "--out", out]
    )
    assert rc == 2
    assert "`--profile` replaces the track's shape" in capsys.readouterr().err


def test_cli_structure_length_needs_a_bridge(tmp_path, capsys):
    rc = cli.main(
        ["solve", *QUICK, "--structure-length", "10", "--out", str(tmp_path / "o")]
    )
    assert rc == 2
    assert (
        "`--structure-length` = 10 m needs `--track bridge`" in capsys.readouterr().err
    )


def test_cli_profile_file_of_the_papers_transition_gives_the_papers_run(tmp_path):
    """Fig. 6's transition written as a profile file (2001 samples, 17 digits)
    and run through `transzone solve --profile`: the CSV's contact force equals
    the plain run's to 1e-6 Q0 (measured 8.4e-9 Q0)."""
    lt = 0.1
    xs = np.linspace(-lt / 2, lt / 2, 2001)
    ks = KS + (KT - KS) * sine_step(xs / lt)
    prof = tmp_path / "fig6.csv"
    np.savetxt(
        prof,
        np.column_stack((xs + 3000.0, ks)),
        fmt="%.17g",
        delimiter=",",
        header="x,k",
        comments="",
    )
    args = [*QUICK, "--length", "40"]
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    rc_a = cli.main(["solve", *args, "--out", str(a)])
    rc = cli.main(
        [
            "solve",
            *args,
            "--profile",
            str(prof),
            "--x-tc",
            str(19.0 - lt / 2),
            "--out",
            str(b),
        ]
    )
    assert rc == rc_a  # 3 for both: 'unsettled' within 40 m
    qa = np.loadtxt(a, delimiter=",", skiprows=1)[:, 2]
    qb = np.loadtxt(b, delimiter=",", skiprows=1)[:, 2]
    assert qa.shape == qb.shape
    assert np.abs(qa - qb).max() <= 1e-6 * VEHICLE.Q0


def test_a_huge_profile_file_is_refused_before_it_is_read(
    tmp_path, capsys, monkeypatch
):
    from app import profiles

    monkeypatch.setattr(profiles, "MAX_FILE_BYTES", 1000)
    path = tmp_path / "huge.csv"
    path.write_text("x,k\n" + "".join(f"{i},1e8\n" for i in range(200)))
    rc = cli.main(
        ["solve", *QUICK, "--profile", str(path), "--out", str(tmp_path / "o")]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert f"stiffness profile file '{path}' is" in err and "at most 1000 bytes" in err


def test_cli_profile_with_a_zeta_column(tmp_path):
    """A stiffness profile file with a zeta column is the Python API's profile
    with those damping ratios (the same Q_max to 1e-12)."""
    prof = tmp_path / "k.csv"
    prof.write_text(
        "x,k,zeta\n0,83.33e6,0.25\n1,416.65e6,0.05\n5,416.65e6,0.05\n6,83.33e6,0.25\n"
    )
    js = tmp_path / "z.json"
    args = [
        "solve",
        *QUICK,
        "--length",
        "40",
        "--v-ratio",
        "0.7",
        "--profile",
        str(prof),
    ]
    assert cli.main([*args, "--out", str(tmp_path / "z.csv"), "--json", str(js)]) in (
        0,
        3,
    )
    samples = ((0.0, 1.0, 5.0, 6.0), (KS, KT, KT, KS), (0.25, 0.05, 0.05, 0.25))
    direct = simulate(
        TRACK, Transition(profile=samples, x_tc=19.0), Vehicle(v_ratio=0.7), LOW40
    )
    doc = json.loads(js.read_text())
    assert doc["q_max_ratio"] == pytest.approx(direct.summary["q_max_ratio"], rel=1e-12)
