"""The cached solver service: `SolverService.solve(case)`.

Two layers on disk (diskcache, see `store.Store`):

* ``responses``: the vehicle-independent part of a run (`solver.response.
  TrackResponse`: Green's-function weights along the path and the unit initial-
  condition response), keyed by track + transition + speed + numerics + the resolved
  domain (x_tc, L). A new wheel mass, dead load or Hertz constant on a known track
  costs only the march. A bogie's response (`solver.wheels.WheelsResponse`,
  on its wheels' paths) is keyed by the same parts and the wheels' offsets.
  The same layer keeps each automatic length decided (`solver.simulate.Domain`,
  keyed by track + transition + speed + numerics), so that another wheel does not
  repeat the reference wheel's runs that decided it.
* ``results``: finished results keyed by the whole case, stored without their track
  response (which is fetched from the first layer when a field snapshot is asked for).

In front of the responses, the newest ones stay in this process's memory (`memory.
MemoryLRU`, TRANSZONE_CACHE_MEMORY_MB, default 512 MiB): a new wheel on a track
just used skips the disk read (~0.1 s at the paper's resolution, more than its
march).

Keys are SHA-256 digests of the parameters' canonical JSON (sorted fields, floats as
Python floats) plus the solver version, so a new solver version never reads old
entries (`clear` removes them). Sizes are bounded (least-recently-used eviction):
defaults 4096 MiB for responses and 1024 MiB for results, or TRANSZONE_CACHE_SIZE_MB
(responses) and TRANSZONE_CACHE_RESULTS_MB; the directory is TRANSZONE_CACHE_DIR or
~/.cache/transzone. Depends on `solver` only (no panel, no bokeh).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from solver.params import (
    Numerics,
    ParameterError,
    RailGeometry,
    Track,
    Transition,
    Vehicle,
)
from solver.response import track_response
from solver.simulate import SOLVER_VERSION, Result, simulate
from solver.wheels import wheels_response

from .memory import MemoryLRU
from .store import Store, WarnOnce

DEFAULT_RESPONSES_MB = 4096
DEFAULT_RESULTS_MB = 1024
DEFAULT_MEMORY_MB = 512  # the newest track responses kept in memory (`memory`)


def default_directory() -> Path:
    env = os.environ.get("TRANSZONE_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(base) / "transzone"


def _env_mb(name, default):
    val = os.environ.get(name)
    if val is None:
        return default
    try:
        mb = float(val)
        if mb <= 0:
            raise ValueError
        return mb
    except ValueError:
        raise ValueError(f"{name} = {val!r} must be a positive size in MiB") from None


@dataclass(frozen=True)
class Case:
    """A full case: track, transition, vehicle (with its speed), numerics and
    the rail top's geometry (default: the paper's straight rail)."""

    track: Track = field(default_factory=Track)
    transition: Transition = field(default_factory=Transition)
    vehicle: Vehicle = field(default_factory=Vehicle)
    numerics: Numerics = field(default_factory=Numerics)
    rail: RailGeometry = field(default_factory=RailGeometry)

    def canonical(self) -> dict:
        out = {
            "track": self.track.canonical(),
            "transition": self.transition.canonical(),
            "vehicle": self.vehicle.canonical(),
            "numerics": self.numerics.canonical(),
        }
        if not self.rail.straight:  # the straight rail keeps the keys it had
            out["rail"] = self.rail.canonical()
        return out

    def replace(self, **changes) -> Case:
        """Case with fields of its parts changed by name, e.g. p=10, M=500, dx=0.1."""
        parts = {
            "track": {},
            "transition": {},
            "vehicle": {},
            "numerics": {},
            "rail": {},
        }
        names = {
            "track": Track.__dataclass_fields__,
            "transition": Transition.__dataclass_fields__,
            "vehicle": Vehicle.__dataclass_fields__,
            "numerics": Numerics.__dataclass_fields__,
            "rail": RailGeometry.__dataclass_fields__,
        }
        for key, val in changes.items():
            owner = [part for part, fields_ in names.items() if key in fields_]
            if not owner:
                raise KeyError(f"unknown case field {key!r}")
            parts[owner[0]][key] = val
        return Case(
            **{
                part: replace(getattr(self, part), **ch) if ch else getattr(self, part)
                for part, ch in parts.items()
            }
        )


def digest(obj: dict) -> str:
    """SHA-256 of the canonical JSON of obj plus the solver version."""
    text = json.dumps(
        {"v": SOLVER_VERSION, "obj": obj}, sort_keys=True, separators=(",", ":")
    )
    return hashlib.sha256(text.encode()).hexdigest()


def result_key(case: Case) -> str:
    return "result-" + digest(case.canonical())


def grid_length(length: float, dx: float) -> float:
    """The computational length as `track_response` rounds it (whole cells)."""
    return int(math.ceil(length / dx - 1e-9)) * dx


def _response_parts(track, transition, v_ratio, numerics, x_tc, length) -> dict:
    # the requested length (solve) and the rounded one (a cached result's
    # summary['length']) must give the same key
    length = grid_length(length, numerics.dx)
    return {
        "track": track.canonical(),
        "transition": transition.canonical(),
        "v_ratio": float(v_ratio),
        "numerics": numerics.canonical(),
        "x_tc": float(x_tc),
        "length": float(length),
    }


def response_key(track, transition, v_ratio, numerics, x_tc, length) -> str:
    parts = _response_parts(track, transition, v_ratio, numerics, x_tc, length)
    return "response-" + digest(parts)


def wheels_key(track, transition, v_ratio, numerics, x_tc, length, offsets) -> str:
    """Key of a bogie's track response: the one-wheel key's parts and the
    wheels' offsets [m] behind the leading one."""
    parts = _response_parts(track, transition, v_ratio, numerics, x_tc, length)
    return "wheels-" + digest({**parts, "offsets": [float(d) for d in offsets]})


def domain_key(case: Case) -> str | None:
    """Key of the automatic length decided for the case's track, transition, speed
    and numerics (`solver.simulate.Domain`); None when the length is given."""
    if case.numerics.length is not None:
        return None
    obj = {
        "track": case.track.canonical(),
        "transition": case.transition.canonical(),
        "v_ratio": float(case.vehicle.v_ratio),
        "numerics": case.numerics.canonical(),
    }
    extent = case.rail.extent()
    if extent is not None:  # a rail geometry may move x_tc and extend the domain
        obj["rail_extent"] = [float(e) for e in extent]
    return "domain-" + digest(obj)


MAX_REFINE = 3  # refinements a command may ask for (each costs ~8x the last run)


def solve_refined(solve, case: Case, refine: int) -> Result:
    """solve(case), then while the result is 'unresolved' and fewer than `refine`
    refinements were made: solve the case at the next finer resolution
    (`Numerics.refined`). A refinement beyond the valid ranges stops the loop
    (the last result stands, with its status)."""
    refine = int(refine)
    if not 0 <= refine <= MAX_REFINE:
        raise ValueError(f"refine = {refine}: an integer in [0, {MAX_REFINE}]")
    res = solve(case)
    done = 0
    asked = {"dx": case.numerics.dx, "f_max": case.numerics.f_max}
    while done < refine and res.status == "unresolved":
        try:
            finer = replace(case, numerics=case.numerics.refined())
        except ParameterError:
            break
        case, note = finer, res.message
        res = solve(case)
        done += 1
        res.summary["refined_because"] = note
    res.summary["refinements"] = done
    if done:
        res.summary["requested"] = asked
    return res


class SolverService:
    """Cached access to the solver; safe to share one directory between processes."""

    def __init__(
        self,
        directory=None,
        responses_mb=None,
        results_mb=None,
        enabled: bool = True,
        memory_mb=None,
        write_behind: bool = False,
    ):
        self.directory = (
            Path(directory) if directory is not None else default_directory()
        )
        self.enabled = bool(enabled)
        # write_behind: a computed track response is returned before it is
        # written to disk (one writer thread; `flush` waits for it), for a
        # long-lived process such as the dashboard, whose next solve then does
        # not wait for 60 MB to be written (a process that exits right after a
        # solve, as the command line does, writes at once)
        self.write_behind = bool(write_behind)
        self._writer = None
        self._pending: list = []
        if responses_mb is None:
            responses_mb = _env_mb("TRANSZONE_CACHE_SIZE_MB", DEFAULT_RESPONSES_MB)
        if results_mb is None:
            results_mb = _env_mb("TRANSZONE_CACHE_RESULTS_MB", DEFAULT_RESULTS_MB)
        self.responses_mb, self.results_mb = float(responses_mb), float(results_mb)
        if memory_mb is None:
            memory_mb = _env_mb("TRANSZONE_CACHE_MEMORY_MB", DEFAULT_MEMORY_MB)
        self.memory_mb = float(memory_mb)
        self._memory = MemoryLRU(int(self.memory_mb * 2**20))
        self._responses = self._results = None
        self._lock = threading.Lock()

    def _stores(self):
        with self._lock:  # threads of one process (the dashboard) share a service
            return self._open_stores()

    def _open_stores(self):
        if self._responses is None and self.enabled:
            once = WarnOnce()  # one CacheWarning for both layers
            self._responses = Store(
                self.directory / "responses", int(self.responses_mb * 2**20), once
            )
            self._results = Store(
                self.directory / "results", int(self.results_mb * 2**20), once
            )
        return self._responses, self._results

    def __getstate__(self):  # picklable for process pools: stores reopen lazily
        state = self.__dict__.copy()
        state["_responses"] = state["_results"] = None
        state["_writer"], state["_pending"] = None, []
        del state["_lock"], state["_memory"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._lock = threading.Lock()
        self._memory = MemoryLRU(int(self.memory_mb * 2**20))

    def _behind(self, fn, *args) -> None:
        """Run fn(*args) on the writer thread (`write_behind`)."""
        with self._lock:
            if self._writer is None:
                self._writer = ThreadPoolExecutor(1, thread_name_prefix="tz-write")
            self._pending = [f for f in self._pending if not f.done()]
            self._pending.append(self._writer.submit(fn, *args))

    def flush(self) -> None:
        """Wait until every response handed to the writer thread is on disk."""
        with self._lock:
            pending, self._pending = self._pending, []
        for fut in pending:
            fut.result()

    def response(self, responses, key: str, compute):
        """(response, hit): the track response under key from memory, else from
        the disk store (or computed and stored there, at once or by the writer
        thread: `write_behind`), then kept in memory."""
        resp = self._memory.get(key)
        if resp is not None:
            return resp, True
        behind = self._behind if self.write_behind else None
        resp, hit = responses.get_or_compute(key, compute, behind=behind)
        self._memory.put(key, resp)
        return resp, hit

    def solve(self, case: Case, progress=None, stream=None, refine: int = 0) -> Result:
        """The result of `case`, refined up to `refine` times while 'unresolved'.

        refine: how often an 'unresolved' result may be replaced by the run of
        the same case at the next finer resolution (`Numerics.refined`: dx
        halved, f_max doubled); 0 (the default) returns the case as asked.
        summary['refinements'] says how many were made (its dx and f_max are the
        ones used) and, if any, summary['requested'] holds the asked dx and f_max.
        The other keys as in `solve_once`.
        """
        return solve_refined(
            lambda c: self.solve_once(c, progress=progress, stream=stream),
            case,
            refine,
        )

    def solve_once(self, case: Case, progress=None, stream=None) -> Result:
        """The result of `case`; summary['cache_hit'] and ['cache_layer'] say how.

        cache_layer is 'result' (the finished result was stored), 'response' (the
        track's response was stored: only the march ran) or None (computed).
        summary['elapsed_s'] is the time of this request [s]; summary['compute_s']
        the solver time of the whole result when it was computed (now, or when
        it was stored: the Green's function, the initial conditions, the march).
        progress(stage, fraction) and stream(n0, cols) as in `solver.simulate`
        (stream is called only when the march runs, not for a stored result).
        """
        t0 = time.perf_counter()
        responses, results = self._stores()
        if not self.enabled:
            res = simulate(
                case.track,
                case.transition,
                case.vehicle,
                case.numerics,
                progress=progress,
                stream=stream,
                rail=case.rail,
            )
            res.summary.update(cache_hit=False, cache_layer=None)
            res.summary["compute_s"] = res.summary["elapsed_s"]
            return res
        rkey = result_key(case)
        res = results.get(rkey)
        if res is not None:
            res.summary.update(cache_hit=True, cache_layer="result")
            res.summary["elapsed_s"] = time.perf_counter() - t0
            res._loader = _ResponseLoader(self, case, res.summary)
            if progress is not None:
                progress("cache", 1.0)
            return res
        hits = []

        def cached(key, compute):
            resp, hit = self.response(responses, key, compute)
            hits.append(hit)
            return resp

        def provider(track, transition, v_ratio, numerics, x_tc, length, v, prog):
            return cached(
                response_key(track, transition, v_ratio, numerics, x_tc, length),
                lambda: track_response(
                    track, transition, v_ratio, numerics, x_tc, length, v, prog
                ),
            )

        def wheels_provider(
            track, transition, v_ratio, numerics, x_tc, length, v, offsets, prog
        ):
            return cached(
                wheels_key(track, transition, v_ratio, numerics, x_tc, length, offsets),
                lambda: wheels_response(
                    track, transition, numerics, x_tc, length, v, offsets, prog
                ),
            )

        # the automatic length, once decided for this track (by the reference
        # wheel), is kept beside the responses: another wheel skips that decision
        dkey = domain_key(case)
        domain = responses.get(dkey) if dkey is not None else None
        res = simulate(
            case.track,
            case.transition,
            case.vehicle,
            case.numerics,
            progress=progress,
            provider=provider,
            stream=stream,
            domain=domain,
            rail=case.rail,
            wheels_provider=wheels_provider,
        )
        if dkey is not None and domain is None and res.domain is not None:
            responses.set(dkey, res.domain)
        hit = bool(hits) and all(hits)  # a hit only if no response was computed
        res.summary.update(cache_hit=hit, cache_layer="response" if hit else None)
        timing = res.summary["timing"]
        res.summary["compute_s"] = (
            timing["green_s"] + timing["initial_s"] + timing["march_s"]
            if hit
            else res.summary["elapsed_s"]
        )
        stored = replace(res, _response=None)
        stored.summary = dict(res.summary, cache_hit=False, cache_layer=None)
        results.set(rkey, stored)
        return res

    def info(self) -> dict:
        responses, results = self._stores()
        if not self.enabled:
            return {"enabled": False, "directory": str(self.directory)}
        return {
            "enabled": True,
            "directory": str(self.directory),
            "solver_version": SOLVER_VERSION,
            "responses": responses.info(),
            "results": results.info(),
            "memory": self._memory.info(),
        }

    def clear(self) -> int:
        responses, results = self._stores()
        if not self.enabled:
            return 0
        self._memory.clear()
        return responses.clear() + results.clear()


class _ResponseLoader:
    """Fetch a cached result's track response, recomputing it if it was evicted.

    A class, not a closure, so that a result served from the cache pickles (e.g.
    back from a process pool; the service pickles without its open stores)."""

    def __init__(self, service: SolverService, case: Case, summary: dict):
        self.service, self.case = service, case
        self.x_tc, self.length = summary["x_tc"], summary["length"]
        self.v = summary["v"]

    def __call__(self):
        responses, _ = self.service._stores()
        c = self.case
        args = (c.track, c.transition, c.vehicle.v_ratio, c.numerics)
        args += (self.x_tc, self.length)
        if c.vehicle.n_wheels > 1:  # a bogie's response, on its wheels' paths
            offsets = c.vehicle.offsets
            return self.service.response(
                responses,
                wheels_key(*args, offsets),
                lambda: wheels_response(
                    c.track,
                    c.transition,
                    c.numerics,
                    self.x_tc,
                    self.length,
                    self.v,
                    offsets,
                ),
            )[0]
        return self.service.response(
            responses, response_key(*args), lambda: track_response(*args, self.v)
        )[0]
