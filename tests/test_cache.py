"""Tests of the cached solver service (cache.service, cache.store) on real disk.

Every test uses a real diskcache directory under tmp_path; the compute-once test
runs two real processes against one directory. The case is small (dx = 0.2 m,
f_max = 800 Hz, L = 14 m): a cold solve takes a few tens of milliseconds once the
kernels are compiled. Its status ('unsettled') is irrelevant here.

The tests of the shared warning, the one-at-a-time eviction, the grid-rounded
response key and the picklable loader were written for defects found here (and
fixed in cache/store.py and cache/service.py).
"""

from __future__ import annotations

import logging
import os
import pickle
import subprocess
import sys
import time
import warnings
from pathlib import Path

import diskcache
import numpy as np
import pytest

import cache.service as service_mod
from cache.service import Case, SolverService, response_key, result_key
from cache.store import CacheWarning, checksum, unpack
from solver.params import Numerics, Transition, Vehicle
from solver.simulate import HISTORY, simulate

BASE = Case(
    transition=Transition(x_tc=6.0),
    numerics=Numerics(dx=0.2, f_max=800.0, length=14.0),
)
ARRAYS = HISTORY
# diskcache culls after the insert that crosses the limit, so the volume may exceed
# it by about one entry plus a few SQLite pages; entries here are <= 55 KiB.
SLACK_BYTES = 64 * 2**10


def reference(case: Case):
    """The case computed without any cache."""
    return simulate(case.track, case.transition, case.vehicle, case.numerics)


def assert_same_arrays(a, b):
    for name in ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.fixture
def calls(monkeypatch):
    """Count the calls of the expensive stage made by the service."""
    count = []
    original = service_mod.track_response

    def counted(*args, **kwargs):
        count.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(service_mod, "track_response", counted)
    return count


@pytest.fixture
def cache_dir(tmp_path):
    return tmp_path / "cache"


@pytest.fixture
def svc(cache_dir):
    return SolverService(cache_dir)


def open_layer(cache_dir, layer):
    """A second, independent handle on one layer's diskcache directory."""
    return diskcache.Cache(str(cache_dir / layer))


def response_key_of(case: Case, res) -> str:
    """The key under which the service stored the run's track response."""
    return response_key(
        case.track,
        case.transition,
        case.vehicle.v_ratio,
        case.numerics,
        res.summary["x_tc"],
        case.numerics.length,
    )


# 1. hits and layers ------------------------------------------------------------


def test_cold_then_result_hit(cache_dir, calls):
    first = SolverService(cache_dir).solve(BASE)
    assert first.summary["cache_hit"] is False
    assert first.summary["cache_layer"] is None
    assert len(calls) == 1
    # a new service on the same directory: the hit comes from disk
    again = SolverService(cache_dir).solve(BASE)
    assert again.summary["cache_hit"] is True
    assert again.summary["cache_layer"] == "result"
    assert len(calls) == 1
    assert_same_arrays(again, first)
    assert again.status == first.status
    assert again.message == first.message
    # elapsed_s is this request (measured around it here); compute_s the original
    t0 = time.perf_counter()
    third = SolverService(cache_dir).solve(BASE)
    request_s = time.perf_counter() - t0
    assert third.summary["elapsed_s"] <= request_s
    assert third.summary["compute_s"] == first.summary["elapsed_s"]
    assert first.summary["compute_s"] == first.summary["elapsed_s"]


def test_a_response_written_behind_is_on_disk_after_flush(cache_dir, calls):
    """write_behind (the dashboard's service): the solve returns the same result,
    the track response reaches the disk on the writer thread (`flush` waits),
    and a new service on the directory (no memory layer) computes nothing."""
    behind = SolverService(cache_dir, write_behind=True)
    new_wheel = BASE.replace(M=500.0)
    first = behind.solve(BASE)
    import threading

    assert any(t.name.startswith("tz-write") for t in threading.enumerate())
    behind.flush()
    assert len(calls) == 1
    assert_same_arrays(first, reference(BASE))
    other = SolverService(cache_dir, memory_mb=0).solve(new_wheel)
    assert other.summary["cache_layer"] == "response"
    assert len(calls) == 1  # read from disk, not computed
    assert_same_arrays(other, reference(new_wheel))


def test_a_second_caller_waits_for_the_entry_written_behind(cache_dir):
    """Store.get_or_compute with behind=: the object comes back at once, the
    lock stays held until the (here held back) writer has stored the entry; a
    second caller meanwhile waits for the lock and then reads the entry instead
    of computing it."""
    import threading

    from cache.store import Store

    store = Store(str(cache_dir / "responses"), 2**30)
    go, written = threading.Event(), threading.Event()

    def held_back(fn, *args):
        def run():
            go.wait()
            fn(*args)
            written.set()

        threading.Thread(target=run).start()

    obj, hit = store.get_or_compute(
        "k", lambda: {"a": np.arange(5.0)}, behind=held_back
    )
    assert not hit and not written.is_set()  # returned before the write
    computed, got = [], []
    second = threading.Thread(
        target=lambda: got.append(
            Store(str(cache_dir / "responses"), 2**30).get_or_compute(
                "k", lambda: computed.append(1)
            )
        )
    )
    second.start()
    second.join(0.3)
    assert second.is_alive() and not got  # waits for the writer's lock
    go.set()
    second.join(30)
    assert got and got[0][1] and not computed and written.wait(30)
    np.testing.assert_array_equal(got[0][0]["a"], obj["a"])


@pytest.mark.parametrize(
    "change", [{"M": 500.0}, {"Q0": 60e3}, {"C_H": 0.9e11}], ids=lambda c: [*c][0]
)
def test_vehicle_change_uses_response_layer(svc, calls, change):
    base = svc.solve(BASE)
    case = BASE.replace(**change)
    t0 = time.perf_counter()
    res = svc.solve(case)
    elapsed = time.perf_counter() - t0
    assert res.summary["cache_hit"] is True
    assert res.summary["cache_layer"] == "response"
    assert len(calls) == 1, "the track response was recomputed for a vehicle change"
    ref = reference(case)
    assert np.allclose(res.Q, ref.Q, rtol=1e-10, atol=0.0)
    assert np.allclose(res.w, ref.w, rtol=1e-10, atol=1e-20)
    assert not np.allclose(res.Q, base.Q, rtol=1e-6), "the change had no effect"
    assert elapsed < 5.0
    assert res.summary["elapsed_s"] <= elapsed
    timing = res.summary["timing"]
    assert res.summary["compute_s"] == pytest.approx(
        timing["green_s"] + timing["initial_s"] + timing["march_s"]
    )
    # and the new case is now a result hit of its own
    assert svc.solve(case).summary["cache_layer"] == "result"
    assert len(calls) == 1


def test_every_dashboard_wheel_shares_the_automatic_domain(svc, calls):
    """The automatic x_tc and L depend on the track, the transition, the speed and
    the numerics only: every wheel mass of the dashboard's range reuses one track
    response (computed once, for the first wheel) and settles in it."""
    from app.web.state import CaseControls

    lo, hi = CaseControls.param["M"].bounds
    case = Case(
        transition=Transition(p=5.0, x_tc=None),
        numerics=Numerics(dx=0.1, f_max=2000.0),
    )
    domains = set()
    for M in (750.0, lo, 300.0, 1500.0, hi):
        res = svc.solve(case.replace(M=M))
        # settled (whether f_max resolves a heavy wheel's ringing is another claim)
        assert res.status != "unsettled", (M, res.message)
        domains.add((res.summary["x_tc"], res.summary["length"]))
    assert len(domains) == 1, domains
    assert len(calls) == 1, f"the Green's function was computed {len(calls)} times"


def test_a_new_wheel_marches_only_itself(svc, calls, monkeypatch):
    """The automatic length, decided once by the reference wheel, is kept beside the
    track response: a new wheel on that track runs one march (its own), and its
    result is bit for bit the uncached run that decides the length again."""
    import solver.simulate as sim

    case = Case(
        transition=Transition(p=5.0, x_tc=None),
        numerics=Numerics(dx=0.2, f_max=800.0),
    )
    marches = []
    original = sim.vehicle_run

    def counting(resp, vehicle, *args, **kwargs):
        marches.append(vehicle.M)
        return original(resp, vehicle, *args, **kwargs)

    monkeypatch.setattr(sim, "vehicle_run", counting)
    svc.solve(case)
    assert marches[0] == sim.REFERENCE_WHEEL.M and marches[-1] == 750.0, marches
    marches.clear()
    computed = len(calls)
    wheel = case.replace(M=400.0, Q0=60e3)
    res = svc.solve(wheel)
    assert res.summary["cache_layer"] == "response"
    assert marches == [400.0], marches
    assert len(calls) == computed
    ref = reference(wheel)
    assert ref.domain == res.domain
    assert ref.summary["length"] == res.summary["length"]
    assert ref.summary["length_extensions"] == res.summary["length_extensions"]
    assert_same_arrays(res, ref)


def test_track_change_misses_both_layers(svc, calls):
    svc.solve(BASE)
    res = svc.solve(BASE.replace(p=4.0))
    assert res.summary["cache_hit"] is False
    assert res.summary["cache_layer"] is None
    assert len(calls) == 2


# 2. keys -----------------------------------------------------------------------


def test_float_canonicalisation_of_keys():
    keys = {
        result_key(Case(vehicle=Vehicle(M=m), numerics=Numerics(substeps=s)))
        for m in (750, 750.0, np.float64(750.0))
        for s in (1, np.int64(1))
    }
    assert len(keys) == 1
    assert result_key(Case()) in keys


@pytest.mark.parametrize(
    "change",
    [
        {"p": 6.0},
        {"lt": 0.2},
        {"direction": "stiff-to-soft"},
        {"x_tc": 7.0},
        {"EI": 6.5e6},
        {"v_ratio": 0.8},
        {"M": 751.0},
        {"Q0": 81e3},
        {"dx": 0.1},
        {"f_max": 900.0},
        {"length": 15.0},
    ],
    ids=lambda c: [*c][0],
)
def test_any_parameter_changes_the_key(change):
    assert result_key(BASE.replace(**change)) != result_key(BASE)


def test_solver_version_and_clear(svc, cache_dir, calls, monkeypatch):
    svc.solve(BASE)
    old_key = result_key(BASE)
    with monkeypatch.context() as m:
        # digest() reads the name bound in cache.service (imported from
        # solver.simulate at import time), so that is the one to change
        m.setattr(service_mod, "SOLVER_VERSION", "999.0.0-test")
        assert result_key(BASE) != old_key
        res = svc.solve(BASE)
        assert res.summary["cache_hit"] is False
        assert res.summary["cache_layer"] is None
        assert len(calls) == 2
        assert svc.info()["solver_version"] == "999.0.0-test"
    # the old entries were unreachable, not overwritten
    assert svc.solve(BASE).summary["cache_layer"] == "result"
    info = svc.info()
    assert info["responses"]["entries"] == 2
    assert info["results"]["entries"] == 2
    assert svc.clear() == 4
    info = svc.info()
    assert info["responses"]["entries"] == 0
    assert info["results"]["entries"] == 0
    with open_layer(cache_dir, "results") as db:
        assert len(db) == 0
    res = svc.solve(BASE)
    assert res.summary["cache_layer"] is None
    assert len(calls) == 3


# 3. corruption -----------------------------------------------------------------


def _truncate(digest, payload):
    return digest, payload[: len(payload) // 2]


def _flip(digest, payload):
    mid = len(payload) // 2
    return digest, payload[:mid] + bytes([payload[mid] ^ 0xFF]) + payload[mid + 1 :]


def _not_a_pickle(digest, payload):
    junk = b"\x80\x05 not a pickle"
    return checksum(junk), junk


def _not_a_tuple(digest, payload):
    return digest, (digest, payload)  # not bytes: e.g. an entry of the old format


@pytest.mark.parametrize("mutate", [_truncate, _flip, _not_a_pickle, _not_a_tuple])
@pytest.mark.parametrize("layers", [("results",), ("responses", "results")])
def test_corrupted_entry_is_recomputed(cache_dir, calls, caplog, mutate, layers):
    ref = SolverService(cache_dir).solve(BASE)
    keys = {"results": result_key(BASE), "responses": response_key_of(BASE, ref)}
    for layer in layers:
        with open_layer(cache_dir, layer) as db:
            assert keys[layer] in db
            payload, digest = db.get(keys[layer], tag=True)
            tag, value = mutate(digest, payload)
            db.set(keys[layer], value, tag=tag)
    with caplog.at_level(logging.WARNING, logger="cache.store"):
        res = SolverService(cache_dir).solve(BASE)
    assert "corrupted" in caplog.text
    if "responses" in layers:
        assert res.summary["cache_hit"] is False
        assert res.summary["cache_layer"] is None
        assert len(calls) == 2
    else:  # only the finished result was damaged: the march re-ran
        assert res.summary["cache_layer"] == "response"
        assert len(calls) == 1
    assert_same_arrays(res, ref)
    # the entries are valid again
    for layer in layers:
        with open_layer(cache_dir, layer) as db:
            payload, digest = db.get(keys[layer], tag=True)
            assert checksum(payload) == digest
            unpack(payload)
    again = SolverService(cache_dir).solve(BASE)
    assert again.summary["cache_layer"] == "result"
    assert_same_arrays(again, ref)


def test_corrupted_response_behind_result_hit(cache_dir, calls):
    """A result hit whose stored response is damaged still gives its field."""
    ref = SolverService(cache_dir).solve(BASE)
    times = [ref.t[len(ref.t) // 2]]
    w_ref = ref.field(times)[2]
    key = response_key_of(BASE, ref)
    with open_layer(cache_dir, "responses") as db:
        payload, digest = db.get(key, tag=True)
        tag, value = _flip(digest, payload)
        db.set(key, value, tag=tag)
    res = SolverService(cache_dir).solve(BASE)
    assert res.summary["cache_layer"] == "result"
    assert len(calls) == 1
    assert np.allclose(res.field(times)[2], w_ref, rtol=1e-10, atol=0.0)
    assert len(calls) == 2


@pytest.mark.parametrize("damage", ["truncate", "empty", "delete"])
def test_damaged_value_file_is_recomputed(cache_dir, calls, damage):
    svc = SolverService(cache_dir)
    svc.solve(BASE)
    files = sorted(cache_dir.rglob("*.val"))
    if not files:
        pytest.skip("diskcache stored no value in a file")
    for path in files:
        if damage == "delete":
            path.unlink()
        else:
            size = path.stat().st_size // 2 if damage == "truncate" else 0
            with open(path, "r+b") as fh:
                fh.truncate(size)
    case = BASE.replace(M=600.0)  # result miss: the stored response is needed
    res = SolverService(cache_dir).solve(case)
    assert res.summary["cache_hit"] is False
    assert res.summary["cache_layer"] is None
    assert len(calls) == 2
    assert np.allclose(res.Q, reference(case).Q, rtol=1e-10, atol=0.0)
    # the response is valid again: another wheel only marches
    res = SolverService(cache_dir).solve(BASE.replace(M=650.0))
    assert res.summary["cache_layer"] == "response"
    assert len(calls) == 2


# 4. unusable directory ---------------------------------------------------------


def _unusable_directory(tmp_path, kind):
    if kind == "under-a-file":
        (tmp_path / "afile").write_text("not a directory")
        return tmp_path / "afile" / "cache"
    if os.name != "posix" or os.geteuid() == 0:
        pytest.skip("permissions are not enforced for root")
    ro = tmp_path / "readonly"
    ro.mkdir()
    ro.chmod(0o500)
    return ro


@pytest.fixture(params=["under-a-file", "read-only"])
def unusable(request, tmp_path):
    path = _unusable_directory(tmp_path, request.param)
    yield path
    if path.exists():
        path.chmod(0o700)


def test_unusable_directory_degrades_to_no_caching(unusable, calls):
    svc = SolverService(unusable)
    with pytest.warns(CacheWarning, match="unusable") as record:
        first = svc.solve(BASE)
    assert all(issubclass(w.category, CacheWarning) for w in record)
    assert first.summary["cache_hit"] is False
    assert_same_arrays(first, reference(BASE))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        second = svc.solve(BASE)
        info = svc.info()
    # nothing on disk, but the track response stays in this process's memory:
    # the second run only marches
    assert second.summary["cache_layer"] == "response"
    assert len(calls) == 1
    assert_same_arrays(second, first)
    assert info["responses"]["enabled"] is False
    assert info["results"]["enabled"] is False
    assert info["memory"]["entries"] == 1
    assert svc.clear() == 0
    third = svc.solve(BASE)  # clear() empties the memory too
    assert third.summary["cache_layer"] is None and len(calls) == 2


def test_unusable_directory_warns_once(unusable):
    svc = SolverService(unusable)
    with pytest.warns(CacheWarning) as record:
        svc.solve(BASE)
    assert len(record) == 1


# 5. size limit and LRU eviction ------------------------------------------------


def test_results_layer_lru_eviction(cache_dir):
    results_mb = 0.4
    limit = int(results_mb * 2**20)
    svc = SolverService(cache_dir, responses_mb=64, results_mb=results_mb)
    order = []  # result keys, least recently used first

    def use(case):
        res = svc.solve(case)
        key = result_key(case)
        if key in order:
            order.remove(key)
        order.append(key)
        return res

    # more early entries than diskcache culls at once (cull_limit = 10), fewer
    # than fit in the limit (~8 KiB each)
    early = [BASE.replace(M=400.0 + i) for i in range(12)]
    for case in early:
        use(case)
    db = open_layer(cache_dir, "results")
    try:
        assert all(result_key(c) in db for c in early), "set-up: limit too small"
        assert use(early[0]).summary["cache_layer"] == "result"  # touch it
        culled = False
        for i in range(300):
            use(BASE.replace(M=600.0 + i))
            present = [key in db for key in order]
            # the evicted entries are always the least recently used ones
            first = present.index(True)
            assert all(present[first:]), f"eviction out of LRU order after {i}"
            assert svc.info()["results"]["size_bytes"] <= limit + SLACK_BYTES
            if first > 0:
                culled = True
            if result_key(early[1]) not in db:
                break
        assert culled, "the size limit was never reached"
        assert result_key(early[1]) not in db
        assert result_key(early[0]) in db, "the recently used entry was evicted"
        assert sum(present) >= 2
        hit = svc.solve(early[0])
        assert hit.summary["cache_layer"] == "result"
    finally:
        db.close()


def test_responses_layer_stays_bounded(cache_dir, calls):
    responses_mb = 0.2  # room for about three ~54 KiB track responses
    limit = int(responses_mb * 2**20)
    svc = SolverService(cache_dir, responses_mb=responses_mb, results_mb=64)
    for i in range(7):
        case = BASE.replace(x_tc=5.0 + 0.25 * i)
        res = svc.solve(case)
        assert res.summary["cache_layer"] is None
        assert svc.info()["responses"]["size_bytes"] <= limit + SLACK_BYTES
    assert len(calls) == 7
    assert np.allclose(res.Q, reference(case).Q, rtol=1e-10, atol=0.0)


def test_eviction_keeps_the_newest_response(cache_dir):
    svc = SolverService(cache_dir, responses_mb=0.2, results_mb=64)
    with open_layer(cache_dir, "responses") as db:
        for i in range(7):
            case = BASE.replace(x_tc=5.0 + 0.25 * i)
            res = svc.solve(case)
            assert response_key_of(case, res) in db, f"newest response gone ({i})"


# 6. compute once across processes ----------------------------------------------

CHILD = """
import os, pickle, sys, time
from pathlib import Path

import cache.service as cs
from cache.service import SolverService

cache_dir, work, name = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
case = pickle.loads((work / "case.pkl").read_bytes())
original = cs.track_response


def slow(*args, **kwargs):
    (work / f"computed-{name}").touch()
    time.sleep(0.8)  # hold the lock long enough for the other process to wait
    return original(*args, **kwargs)


cs.track_response = slow
service = SolverService(cache_dir)
(work / f"ready-{name}").touch()
while not (work / "go").exists():
    time.sleep(0.002)
t0 = time.time()
res = service.solve(case)
out = {"layer": res.summary["cache_layer"], "Q": res.Q, "t0": t0, "t1": time.time()}
(work / f"out-{name}.pkl").write_bytes(pickle.dumps(out))
"""


def test_two_processes_compute_once(tmp_path, cache_dir):
    work = tmp_path / "work"
    work.mkdir()
    (work / "case.pkl").write_bytes(pickle.dumps(BASE))
    root = str(Path(service_mod.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    names = ["a", "b"]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", CHILD, str(cache_dir), str(work), name],
            cwd=root,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for name in names
    ]
    try:
        deadline = time.monotonic() + 60.0
        while not all((work / f"ready-{n}").exists() for n in names):
            for p in procs:
                if p.poll() is not None:
                    pytest.fail(f"child exited early: {p.communicate()[1].decode()}")
            assert time.monotonic() < deadline, "children did not start"
            time.sleep(0.01)
        (work / "go").touch()
        for p in procs:
            _, err = p.communicate(timeout=30.0)
            assert p.returncode == 0, err.decode()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    outs = [pickle.loads((work / f"out-{n}.pkl").read_bytes()) for n in names]
    computed = sorted(work.glob("computed-*"))
    assert len(computed) == 1, f"the track response was computed {len(computed)}x"
    # the two solves really overlapped (else the test proves nothing)
    assert max(o["t0"] for o in outs) < min(o["t1"] for o in outs)
    layers = sorted(str(o["layer"]) for o in outs)
    assert layers[0] == "None" and layers[1] in ("response", "result"), layers
    assert np.array_equal(outs[0]["Q"], outs[1]["Q"])
    with open_layer(cache_dir, "responses") as db:
        keys = list(db.iterkeys())
    assert len(keys) == 1, keys  # one response and no lock left behind
    assert SolverService(cache_dir).solve(BASE).summary["cache_layer"] == "result"


STUCK = """
import sys, time
from pathlib import Path
import cache.service as cs
from cli_case import CASE

work = Path(sys.argv[2])


def stuck(*args, **kwargs):  # computing, with the lock held, until killed
    (work / "computing").touch()
    time.sleep(600)


cs.track_response = stuck
cs.SolverService(sys.argv[1]).solve(CASE)
"""
CLI_FLAGS = ["--x-tc", "6", "--dx", "0.2", "--f-max", "800", "--length", "14"]


def _held_by_another(lock_dir: Path) -> bool:
    """True when some lock file in lock_dir is locked by another process."""
    import fcntl

    for path in lock_dir.glob("*"):
        with open(path, "rb") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(fh, fcntl.LOCK_UN)
    return False


def test_killed_solve_does_not_block_the_next(tmp_path, cache_dir):
    """A solve killed (SIGKILL) while it computes a track, holding the
    compute-once lock: the next `transzone solve` of the case computes it in
    about the time of a cold solve, with the same numbers."""
    work = tmp_path / "work"
    work.mkdir()
    (work / "cli_case.py").write_text(
        "from cache.service import Case\nfrom solver.params import Numerics, "
        "Transition\nCASE = Case(transition=Transition(x_tc=6.0), numerics="
        "Numerics(dx=0.2, f_max=800.0, length=14.0))\n"
    )
    root = str(Path(service_mod.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (root, str(work), env.get("PYTHONPATH")) if p
    )
    child = subprocess.Popen(
        [sys.executable, "-c", STUCK, str(cache_dir), str(work)],
        cwd=root,
        env=env,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not (work / "computing").exists():
            if child.poll() is not None:
                pytest.fail(f"child exited early: {child.communicate()[1].decode()}")
            assert time.monotonic() < deadline, "the child never started computing"
            time.sleep(0.01)
        assert _held_by_another(cache_dir / "responses" / "locks")
    finally:
        child.kill()  # SIGKILL: no cleanup of any kind runs in the child
        child.communicate()

    def cli(cache, name):
        t0 = time.monotonic()
        done = subprocess.run(
            [sys.executable, "-m", "app.cli", "solve", *CLI_FLAGS, "--quiet"]
            + ["--cache-dir", str(cache), "--out", str(work / f"{name}.csv")],
            cwd=root,
            env=env,
            capture_output=True,
            timeout=300,
        )
        assert done.returncode in (0, 3), done.stderr.decode()
        return time.monotonic() - t0, np.loadtxt(
            work / f"{name}.csv", delimiter=",", skiprows=1
        )

    cold_s, cold = cli(tmp_path / "fresh", "cold")  # the same solve, fresh cache
    after_s, after = cli(cache_dir, "after")
    assert not _held_by_another(cache_dir / "responses" / "locks")
    np.testing.assert_array_equal(after, cold)
    assert after_s < 2.0 * cold_s + 5.0, (after_s, cold_s)
    expected = reference(BASE)
    np.testing.assert_allclose(after[:, 2], expected.Q, rtol=1e-8)


# 7. progress -------------------------------------------------------------------


def test_progress_cold_and_warm(svc):
    events = []
    svc.solve(BASE, progress=lambda stage, frac: events.append((stage, frac)))
    stages = {s for s, _ in events}
    assert {"green", "initial", "march"} <= stages
    for stage in ("green", "initial", "march"):
        fracs = [f for s, f in events if s == stage]
        assert all(0.0 <= f <= 1.0 for f in fracs)
        assert fracs == sorted(fracs)
        assert fracs[-1] == 1.0
    assert events[-1] == ("march", 1.0)

    events.clear()
    svc.solve(BASE, progress=lambda stage, frac: events.append((stage, frac)))
    assert events == [("cache", 1.0)]

    events.clear()
    svc.solve(BASE.replace(M=500.0), progress=lambda s, f: events.append((s, f)))
    # response hit: only the march ran, reporting after each block
    fracs = [f for _, f in events]
    assert {s for s, _ in events} == {"march"} and len(fracs) > 5
    assert fracs == sorted(fracs) and fracs[-1] == 1.0


def test_stream_delivers_the_histories_of_the_result(svc):
    """Streamed blocks, concatenated, are the result's arrays, bit for bit; a
    stored result streams nothing; a response hit streams (the march runs)."""
    for case, layer in ((BASE, None), (BASE.replace(M=500.0), "response")):
        blocks = []
        res = svc.solve(case, stream=lambda n0, cols, b=blocks: b.append((n0, cols)))
        assert res.summary["cache_layer"] == layer
        starts = [n0 for n0, _ in blocks]
        assert starts[0] == 0 and len(blocks) > 5
        last = max(i for i, n0 in enumerate(starts) if n0 == 0)  # last (re)start
        run = blocks[last:]
        for name in ARRAYS:
            got = np.concatenate([cols[name] for _, cols in run])
            assert np.array_equal(got, getattr(res, name)), name
        sizes = np.cumsum([0] + [len(cols["t"]) for _, cols in run[:-1]])
        assert [n0 for n0, _ in run] == list(sizes)
    stored = []
    svc.solve(BASE, stream=lambda n0, cols: stored.append(n0))
    assert stored == []


# 8. field snapshots from cached results ----------------------------------------


def test_field_from_cached_result(cache_dir, calls):
    first = SolverService(cache_dir).solve(BASE)
    times = [0.0, first.t[len(first.t) // 2], first.t[-1]]
    x0, t0, w0 = first.field(times)
    _, _, c0 = first.field(times, load="constant")
    assert len(calls) == 1

    cached = SolverService(cache_dir).solve(BASE)
    assert cached.summary["cache_layer"] == "result"
    assert cached._response is None  # stored without its track response
    x1, t1, w1 = cached.field(times)
    assert len(calls) == 1, "the stored track response was not used"
    assert np.array_equal(x1, x0) and np.array_equal(t1, t0)
    assert np.allclose(w1, w0, rtol=1e-10, atol=1e-14 * np.abs(w0).max())
    _, _, c1 = cached.field(times, load="constant")
    assert np.allclose(c1, c0, rtol=1e-10, atol=1e-14 * np.abs(c0).max())

    with open_layer(cache_dir, "responses") as db:
        db.clear()
    again = SolverService(cache_dir).solve(BASE)
    assert again.summary["cache_layer"] == "result"
    _, _, w2 = again.field(times)
    assert len(calls) == 2  # the evicted response was recomputed
    assert np.allclose(w2, w0, rtol=1e-10, atol=1e-14 * np.abs(w0).max())
    assert SolverService(cache_dir).info()["responses"]["entries"] == 1


@pytest.mark.parametrize("length", [14.1, None], ids=["off-grid", "auto"])
def test_field_from_cached_result_off_grid_length(cache_dir, calls, length):
    case = BASE.replace(length=length)
    SolverService(cache_dir).solve(case)
    n_cold = len(calls)
    cached = SolverService(cache_dir).solve(case)
    assert cached.summary["cache_layer"] == "result"
    cached.field([cached.t[-1]])
    assert len(calls) == n_cold


def test_cached_result_pickles(svc):
    svc.solve(BASE)
    cached = svc.solve(BASE)
    assert cached.summary["cache_layer"] == "result"
    back = pickle.loads(pickle.dumps(cached))
    assert_same_arrays(back, cached)


def test_pack_round_trip_shares_one_writable_buffer():
    """`store.pack`/`unpack`: arrays (contiguous, strided, complex) and plain
    objects come back equal; from a bytearray the arrays are writable views of it
    (no copy); a cut payload is refused."""
    from cache.store import pack

    obj = {
        "C": np.arange(12.0).reshape(3, 4),
        "strided": np.arange(12.0).reshape(3, 4)[:, ::2],
        "z": np.array([1 + 2j, 3 - 4j]),
        "meta": {"n": 3, "name": "x"},
    }
    buf = bytearray(pack(obj))
    back = unpack(buf)
    for key in ("C", "strided", "z"):
        np.testing.assert_array_equal(back[key], obj[key])
    assert back["meta"] == obj["meta"]
    assert back["C"].flags.writeable
    back["C"][0, 0] = 99.0  # the array is a view of the buffer
    assert unpack(buf)["C"][0, 0] == 99.0
    with pytest.raises(ValueError):
        unpack(bytes(buf[: len(buf) - 8]))


# 7. the newest responses in memory ---------------------------------------------


def test_a_new_wheel_on_a_track_just_used_skips_the_disk(cache_dir, calls):
    """The service keeps the newest track responses in memory: with the disk
    layer emptied behind its back, a new wheel mass is still only marched (the
    same numbers as `with_mass` of the first run, bit for bit), while a second
    service on the same directory (another process) has to compute the track."""
    from solver.simulate import with_mass

    svc = SolverService(cache_dir)
    first = svc.solve(BASE)
    with open_layer(cache_dir, "responses") as layer:
        assert len(layer) >= 1
        layer.clear()
    heavy = svc.solve(BASE.replace(M=1200.0))
    assert heavy.summary["cache_layer"] == "response" and len(calls) == 1
    assert_same_arrays(heavy, with_mass(first, 1200.0))
    other = SolverService(cache_dir).solve(BASE.replace(M=900.0))
    assert other.summary["cache_layer"] is None and len(calls) == 2


def test_the_memory_is_bounded_and_keeps_no_field_spectra(cache_dir, calls):
    """A limit below one response keeps nothing (the disk serves the next
    wheel); within the limit, a field snapshot computed on a memory-served
    result fills that result's own spectra, not the kept response's (the
    memory's bytes stay those of the response's arrays)."""
    tiny = SolverService(cache_dir / "tiny", memory_mb=0.01)
    tiny.solve(BASE)
    assert tiny.info()["memory"]["entries"] == 0
    assert tiny.solve(BASE.replace(M=1200.0)).summary["cache_layer"] == "response"
    svc = SolverService(cache_dir)
    svc.solve(BASE)
    before = svc.info()["memory"]
    res = svc.solve(BASE.replace(M=1200.0))
    res.field([0.01, 0.02])
    assert "op" in res.track_response()._cache  # the operator and spectra: its own
    assert svc.info()["memory"] == before
    again = svc.solve(BASE.replace(M=1300.0))
    assert "op" not in again.track_response()._cache


def test_a_responses_constant_load_sums_travel_with_it(cache_dir, calls):
    """The constant-load row sums C*1, Ct*1 of a track response are made once:
    the memory layer's copies share them (a new wheel does not sum the weights
    again), its pickle carries them, and a pickle stored without them gets them
    back; every one equals the row sums of the response's own weights."""
    import pickle

    from cache.memory import detached

    svc = SolverService(cache_dir)
    resp = svc.solve(BASE).track_response()
    sums = (resp.C.sum(axis=1), resp.Ct.sum(axis=1))
    copy = detached(resp)
    assert all(a is b for a, b in zip(copy._const, resp._const, strict=True))
    again = svc.solve(BASE.replace(M=1200.0)).track_response()
    assert all(a is b for a, b in zip(again._const, resp._const, strict=True))
    state = resp.__getstate__()
    old = dict(state)
    del old["_const"]  # as an entry stored by solver 0.3.5 before session 13
    for r in (pickle.loads(pickle.dumps(resp)), type(resp).__new__(type(resp))):
        if "_const" not in vars(r):
            r.__setstate__(old)
        for got, want in zip(r.unit_constant_load(), sums, strict=True):
            np.testing.assert_array_equal(got, want)


def test_memory_lru_evicts_the_least_recently_used():
    """MemoryLRU by its arrays' bytes: three 1 MB entries in a 3.5 MB limit, a
    fourth evicts the least recently used (the first, unless it was read)."""
    from types import SimpleNamespace

    from cache.memory import MemoryLRU

    def entry():
        return SimpleNamespace(a=np.zeros(2**17), meta={"x": 1})  # 1 MiB

    mem = MemoryLRU(int(3.5 * 2**20))
    for key in "abc":
        assert mem.put(key, entry())
    assert mem.get("a") is not None  # now the most recently used
    mem.put("d", entry())
    assert mem.get("b") is None and mem.get("a") is not None
    assert mem.info() == {"entries": 3, "bytes": 3 * 2**20, "limit_bytes": mem.limit}
    assert not mem.put("big", SimpleNamespace(a=np.zeros(2**19)))  # 4 MiB
    assert mem.info()["entries"] == 3
