"""Parameter sweeps through the cached solver service.

    ds = sweep(base_case, {"lt": [0.1, 1, 5], "v_ratio": [0.5, 0.9]})

`sweep` runs every cell of the product grid of `axes` (case field names -> 1-D
values, in order) and returns a labelled `xarray.Dataset`: one coordinate per axis
(the dims, in the given order, with units and long_name), one data variable per metric
(NaN where a cell failed or was cancelled), `status` and `message` (str) for every
cell, and the base case (JSON) and the solver version as attributes. `iter_sweep`
streams the cells as they finish (any order), so a heatmap can fill cell by cell;
`sweep` is built on it and calls `on_result(index, values, row)` for each cell.

Failures never stop a sweep; they are recorded in `status`:

* the solver's own status ('ok', 'unsettled', 'unstable', 'unresolved', 'diverged'),
* 'invalid: <message>' for a `ParameterError` (the case could not be built, e.g.
  p = 0.5, or the solver rejected it, e.g. a too short `length`),
* 'error: <Type>: <message>' for any other exception (also a lost worker),
* 'cancelled' for the cells not run because `cancel` was set.

Sharing the track response. Cells that differ only in vehicle fields (M, Q0, C_H) have
the same track response (Green's-function weights and initial-condition response),
the expensive part of a run. The cells are grouped by track (everything but M, Q0,
C_H); a group's first cell (its *leader*) is submitted alone and the other cells (its
*followers*) are released only when the leader has finished, so the service's
'responses' layer serves them and only the march runs (split into at most one chunk
per worker, so a long wheel-mass axis still runs in parallel). This is preferred to
submitting the followers at once and relying on the cache's compute-once lock: a
follower blocked on the lock would hold a worker idle while the leader computes.
With the cache disabled, the whole group runs as one task that keeps the response
in memory (`run_cases`). Independent tracks run in parallel; at most two tasks per
worker are in flight, so followers jump the queue and a cancellation takes effect
quickly. Cells whose finished result is already in the 'results' layer are read in
this process and never submitted (a warm sweep needs no worker at all).

Cancellation (`cancel` set, or the stream closed early): nothing more is submitted
and the pending tasks are cancelled; tasks already running are not killed (a worker
may hold the cache's compute-once lock, which a killed process would leave held
until it expires) -- they finish in the background and their results still land in
the cache, but their cells are reported 'cancelled'. The workers of the local pool
ignore Ctrl-C (the parent's SIGINT handling decides, see `transzone sweep`).

Executors (`executor=`): None or 'processes' -> a local ProcessPoolExecutor
('spawn' context, safe with numba's threads; one worker per CPU, at most one per
cell; numba threads per worker = CPUs // workers, see `numba_threads`) that is
shut down afterwards;
'serial' -> one thread in this process; any `concurrent.futures.Executor` is used
as is; a 'tcp://host:port' address (any 'scheme://...') -> a `distributed.Client`
connected to it and closed afterwards; a `distributed.Client` is used as is (as is a
`distributed` cluster object, through a client made and closed here). The task
function `run_cases` is a module-level function that Dask workers import; it builds
a SolverService from a picklable config (directory, sizes, enabled) and returns
small plain dicts (`row`s: metrics + status + message + cache_layer), never the full
Result. With a remote cluster the cache directory must be the same path on the
workers (a shared file system); otherwise each worker caches on its own.

`sweep_to_file(ds, path)` writes NetCDF3 (.nc, scipy engine; strings as fixed-width
char arrays) or a tidy CSV (one row per cell); `load_sweep(path)` reads either back.
Depends on `solver`, numpy and xarray (imported when a Dataset is built); no GUI
library.
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import json
import math
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import fields

import numpy as np

from solver.params import (
    DIRECTIONS,
    Numerics,
    ParameterError,
    SHAPES,
    RailGeometry,
    Track,
    Transition,
    SPRUNG_FIELDS,
    Vehicle,
)
from solver.simulate import SOLVER_VERSION, compute_response, simulate

from .service import Case, SolverService, result_key, response_key, solve_refined

# ------------------------------------------------------------------ axes, metrics

# Case fields that can be swept: name -> (units, long_name). The profiles
# ('profile', 'rail_profile') cannot.
AXIS_INFO: dict[str, tuple[str, str]] = {
    "EI": ("N m^2", "bending stiffness of the beam"),
    "rho": ("kg/m", "mass of the beam per unit length"),
    "k_soft": ("N/m^2", "foundation stiffness of the soft side"),
    "zeta": ("1", "foundation damping ratio"),
    "p": ("1", "stiffness ratio stiff/soft"),
    "lt": ("m", "length of the transition"),
    "direction": ("", "direction of travel across the transition"),
    "shape": ("", "form of each change of stiffness"),
    "structure_length": ("m", "length of the structure (bridge, culvert)"),
    "slab_length": ("m", "length of the approach slab"),
    "slab_p": ("1", "stiffness ratio slab/soft"),
    "steps": ("1", "jumps of each stepped change of stiffness"),
    "x_tc": ("m", "centre of the transition"),
    "v_ratio": ("1", "speed / c_ph,min of the soft side"),
    "M": ("kg", "wheel mass"),
    "Q0": ("N", "dead load"),
    "C_H": ("N/m^1.5", "Hertz constant"),
    "m_bogie": ("kg", "bogie share over the wheel"),
    "k_primary": ("N/m", "primary suspension stiffness"),
    "c_primary": ("N s/m", "primary suspension damping"),
    "m_body": ("kg", "car body share over the wheel"),
    "k_secondary": ("N/m", "secondary suspension stiffness"),
    "c_secondary": ("N s/m", "secondary suspension damping"),
    "wheelbase": ("m", "distance between a bogie's two wheels (0: one wheel)"),
    "I_bogie": ("kg m^2", "pitch inertia of the bogie frame's share"),
    "bogie_distance": ("m", "distance between a car's bogie centres (0: one bogie)"),
    "I_body": ("kg m^2", "pitch inertia of the car body's share"),
    "dip_depth": ("m", "depth of the rail's dip (> 0: the rail lower)"),
    "dip_length": ("m", "length of the rail's dip"),
    "dip_at": ("m", "centre of the rail's dip from the transition centre"),
    "dx": ("m", "grid step"),
    "f_max": ("Hz", "truncation frequency"),
    "length": ("m", "computational length"),
    "df": ("Hz", "frequency step of the Green's function"),
    "sigma": ("1/s", "real part of the Laplace variable"),
    "lag_tol": ("1", "relative size of |g| below which lags are cut"),
    "eigenfield_tol": ("1", "eigenfield tolerance for the automatic x_tc"),
    "settle_tol": ("1", "allowed |Q/Q0 - 1| at the end of the run"),
    "period_factor": ("1", "period of the frequency grid / lag span"),
    "substeps": ("1", "time steps per Nyquist step"),
    "lag_taper": ("cycles", "periods of a frequency kept along the lags (0: all)"),
}
# a field added to the parameter classes later is sweepable too (without units)
for _cls in (Track, Transition, Vehicle, Numerics, RailGeometry):
    for _f in fields(_cls):
        if _f.name not in ("profile", "rail_profile"):
            AXIS_INFO.setdefault(_f.name, ("", _f.name))
AXIS_NAMES = tuple(AXIS_INFO)
# Axes of names, not numbers, and their choices
TEXT_AXES = {"direction": DIRECTIONS, "shape": SHAPES}
# User-facing aliases (besides '-' for '_' and any letter case): CLI spellings.
AXIS_ALIASES = {"mass": "M", "wheel_mass": "M"}
# Fields that do not change the track response (only the march depends on them;
# a rail geometry's place and length only where they move the domain).
# (a bogie's wheelbase and a car's bogie distance move the wheels' paths: not
# among them)
VEHICLE_FIELDS = ("M", "Q0", "C_H", *SPRUNG_FIELDS, "I_bogie", "I_body")


def _metric_contact_events(s):
    return float(len(s.get("contact_loss") or []))


# name -> (units, long_name, summary -> float)
METRICS: dict[str, tuple[str, str, Callable[[dict], float]]] = {
    "q_max_ratio": ("1", "max(Q)/Q0", lambda s: s["q_max_ratio"]),
    "q_min_ratio": ("1", "min(Q)/Q0", lambda s: s["q_min_ratio"]),
    "contact_loss_duration": (
        "s",
        "total duration of contact loss",
        lambda s: s["contact_loss_duration"],
    ),
    "energy_difference": (
        "J",
        "energy input of the oscillator minus that of the constant load",
        lambda s: s["energy_difference"],
    ),
    "contact_loss_events": (
        "1",
        "number of contact-loss intervals",
        _metric_contact_events,
    ),
    "speed": ("m/s", "speed v of the wheel", lambda s: s["v"]),
    "domain_length": ("m", "computational length used", lambda s: s["length"]),
    "elapsed_s": ("s", "run time of the case", lambda s: s["elapsed_s"]),
}
DEFAULT_METRICS = (
    "q_max_ratio",
    "q_min_ratio",
    "contact_loss_duration",
    "energy_difference",
)
CANCELLED = "cancelled"
POLL_S = 0.05  # how often the cancel flag is looked at while waiting


class SweepError(ValueError):
    """An axis or a metric of a sweep is malformed; the message names it.

    From `check_axes`: `axis` (the Case field), `value` and `cause` (the
    ParameterError of that value) say which value of which axis was refused.
    """

    def __init__(self, message: str, axis=None, value=None, cause=None):
        super().__init__(message)
        self.axis, self.value, self.cause = axis, value, cause


def axis_name(name: str) -> str:
    """The Case field name for an axis name or alias ('v-ratio' -> 'v_ratio')."""
    if name in AXIS_INFO:
        return name
    key = str(name).strip().replace("-", "_")
    if key.lower() in AXIS_ALIASES:
        return AXIS_ALIASES[key.lower()]
    for field_name in AXIS_INFO:
        if field_name.lower() == key.lower():
            return field_name
    raise SweepError(
        f"unknown axis {name!r}; valid names: {', '.join(AXIS_NAMES)} "
        "(aliases: v-ratio, mass, q0, x-tc, f-max, ...)"
    )


def _axis_values(name: str, values) -> np.ndarray:
    if isinstance(values, (str, bytes)):
        values = [values]
    arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values)
    if arr.ndim != 1 or arr.size == 0:
        raise SweepError(f"axis {name!r} must be a non-empty 1-D list of values")
    if name in TEXT_AXES:
        out = np.array([str(v) for v in arr], dtype=object)
        choices = TEXT_AXES[name]
        bad = [v for v in out if v not in choices]
        if bad:
            raise SweepError(
                f"axis {name!r}: {bad[0]!r} is not one of {', '.join(choices)}"
            )
    else:
        try:
            out = arr.astype(float)
        except (TypeError, ValueError):
            raise SweepError(
                f"axis {name!r} must hold numbers, got {values!r}"
            ) from None
        if not np.all(np.isfinite(out)):
            raise SweepError(f"axis {name!r} has a non-finite value: {values!r}")
        if name == "substeps":
            if not np.all(out == np.round(out)):
                raise SweepError("axis 'substeps' must hold whole numbers")
            out = out.astype(np.int64)
    if len(set(out.tolist())) != out.size:
        raise SweepError(f"axis {name!r} has repeated values: {list(out)!r}")
    return out


def normalize_axes(axes: Mapping[str, Sequence]) -> OrderedDict:
    """{Case field name: 1-D numpy array} in the given order; SweepError if bad."""
    if not isinstance(axes, Mapping) or not axes:
        raise SweepError("a sweep needs at least one axis (name -> values)")
    out = OrderedDict()
    for raw, values in axes.items():
        name = axis_name(raw)
        if name in out:
            raise SweepError(f"axis {name!r} is given twice (as {raw!r})")
        out[name] = _axis_values(name, values)
    return out


def normalize_metrics(metrics) -> tuple[str, ...]:
    if isinstance(metrics, str):
        metrics = [metrics]
    out = []
    for m in metrics:
        if m not in METRICS:
            raise SweepError(
                f"unknown metric {m!r}; valid metrics: {', '.join(METRICS)}"
            )
        if m not in out:
            out.append(m)
    if not out:
        raise SweepError("at least one metric is needed")
    return tuple(out)


def _scalar(name, value):
    """A plain Python value for the Case field `name`."""
    if name in TEXT_AXES:
        return str(value)
    if name == "substeps":
        return int(value)
    return float(value)


def cells(base_case: Case, axes: Mapping[str, np.ndarray]):
    """Yield (index, values, case_or_ParameterError) for every cell, in C order."""
    names = list(axes)
    for index in itertools.product(*(range(len(axes[n])) for n in names)):
        values = {n: _scalar(n, axes[n][i]) for n, i in zip(names, index, strict=True)}
        try:
            yield index, values, base_case.replace(**values)
        except ParameterError as exc:
            yield index, values, exc


def check_axes(base_case: Case, axes: Mapping[str, Sequence]) -> OrderedDict:
    """Normalized axes; SweepError naming the axis if one of its values makes every
    cell it is part of invalid (e.g. p = 0.5). Used by the command line, where that
    is an input error; `sweep` itself records such cells as 'invalid: ...'."""
    axes = normalize_axes(axes)
    for name, values in axes.items():
        for value in values:
            value = _scalar(name, value)
            try:
                base_case.replace(**{name: value})
                continue
            except ParameterError as exc:
                first = exc
            others = {n: v for n, v in axes.items() if n != name}
            ok = False
            for combo in itertools.product(*others.values()):
                fields_ = {n: _scalar(n, v) for n, v in zip(others, combo, strict=True)}
                try:
                    base_case.replace(**fields_, **{name: value})
                    ok = True
                    break
                except ParameterError:
                    pass
            if not ok:
                raise SweepError(
                    f"axis {name!r}: value {value!r}: {first}", name, value, first
                )
    return axes


def track_group_key(case: Case) -> str:
    """Cells with equal keys share the track response (they differ in the
    vehicle's fields but its speed: M, Q0, C_H and the sprung stages, or in the
    rail geometry but where it lies, which may move the domain)."""
    canon = case.canonical()
    canon["vehicle"] = {
        k: v for k, v in canon["vehicle"].items() if k not in VEHICLE_FIELDS
    }
    if "rail" in canon:
        canon["rail"] = case.rail.extent()
    return json.dumps(canon, sort_keys=True)


# ------------------------------------------------------------------ worker side


def service_config(
    service: SolverService, numba_threads: int | None = None, refine: int = 0
) -> dict:
    """The picklable configuration a worker rebuilds the service from (and the
    refinements its cases may take, `SolverService.solve`)."""
    return {
        "directory": str(service.directory),
        "responses_mb": float(service.responses_mb),
        "results_mb": float(service.results_mb),
        "enabled": bool(service.enabled),
        "numba_threads": numba_threads,
        "refine": int(refine),
    }


_SERVICES: dict = {}  # per worker process: config -> SolverService (stores stay open)
_SERVICES_LOCK = threading.Lock()


def _service_for(config: dict) -> SolverService:
    """The worker's service for `config`, shared by the threads of the process.

    Its stores are opened here, under a lock: `SolverService._stores` opens them
    lazily and one after the other, so a second thread could otherwise see the
    'responses' layer open and the 'results' layer still None.
    """
    key = (
        config["directory"],
        config["responses_mb"],
        config["results_mb"],
        config["enabled"],
    )
    with _SERVICES_LOCK:
        svc = _SERVICES.get(key)
        if svc is None:
            svc = SolverService(
                directory=config["directory"],
                responses_mb=config["responses_mb"],
                results_mb=config["results_mb"],
                enabled=config["enabled"],
            )
            svc._stores()
            _SERVICES[key] = svc
    return svc


# glibc's malloc tuning for the solver's large temporary arrays (see _tune_malloc)
MMAP_THRESHOLD_BYTES = 32 * 2**20
TRIM_THRESHOLD_BYTES = 128 * 2**20
_MALLOC_TUNED = False


def _tune_malloc() -> bool:
    """Undo, in a Dask worker, the malloc setting that slows the solver by ~30 %.

    Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536 (to hand freed
    memory back to the OS). Setting any malloc threshold turns off glibc's dynamic
    mmap threshold, so every array above 128 KiB is then a fresh mmap whose pages
    fault in on first touch: a case took 155-190 ms in a worker against 115-130 ms
    in a plain process. A fixed 32 MiB mmap threshold (and 128 MiB trim threshold)
    lets malloc reuse freed heap memory again. Only where that variable is set,
    once per process; True when applied.
    """
    global _MALLOC_TUNED
    if _MALLOC_TUNED or "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return _MALLOC_TUNED
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc
        return False
    M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # <malloc.h>
    ok = libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
    ok = libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1 and ok
    _MALLOC_TUNED = ok
    return ok


def _set_numba_threads(n) -> None:
    if not n:
        return
    import numba

    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))


def _nan_row(status: str, message: str = "") -> dict:
    row = {m: math.nan for m in METRICS}
    row.update(status=status, message=message, cache_layer=None, refinements=0)
    return row


def summary_row(summary: dict) -> dict:
    """The small plain dict of a finished case: every metric, status, message."""
    row = {}
    for name, (_, _, get) in METRICS.items():
        try:
            row[name] = float(get(summary))
        except (KeyError, TypeError, ValueError):
            row[name] = math.nan
    row["status"] = str(summary.get("status"))
    row["message"] = str(summary.get("message", ""))
    row["cache_layer"] = summary.get("cache_layer")
    row["refinements"] = int(summary.get("refinements", 0))
    return row


def _error_row(exc: BaseException) -> dict:
    if isinstance(exc, ParameterError):
        return _nan_row(f"invalid: {exc}", str(exc))
    text = f"{type(exc).__name__}: {exc}"
    return _nan_row(f"error: {text}", text)


def run_cases(config: dict, cases: Sequence[Case]) -> list[dict]:
    """Task function (runs on a worker): solve `cases` in order -> list of rows.

    With the cache enabled each case goes through `SolverService.solve` (cases on the
    same track are served by the 'responses' layer); with it disabled, the track
    response of the first case is kept in memory for the others of the same track.
    Exceptions are recorded in the row, never raised.
    """
    _set_numba_threads(config.get("numba_threads"))
    _tune_malloc()
    service = _service_for(config)
    refine = int(config.get("refine", 0))
    memo: dict = {}

    def provider(track, transition, v_ratio, numerics, x_tc, length, v, prog):
        key = response_key(track, transition, v_ratio, numerics, x_tc, length)
        if key not in memo:
            memo.clear()  # one track at a time: bounded memory
            memo[key] = compute_response(
                track, transition, v_ratio, numerics, x_tc, length, v, prog
            )
        return memo[key]

    rows = []
    for case in cases:
        try:
            if service.enabled:
                summary = service.solve(case, refine=refine).summary
            else:
                summary = solve_refined(
                    lambda c: simulate(
                        c.track,
                        c.transition,
                        c.vehicle,
                        c.numerics,
                        provider=provider,
                        rail=c.rail,
                    ),
                    case,
                    refine,
                ).summary
                summary = dict(summary, cache_hit=False, cache_layer=None)
            rows.append(summary_row(summary))
        except Exception as exc:  # recorded; a failed case never stops the sweep
            rows.append(_error_row(exc))
    return rows


def _cached_row(service: SolverService, case: Case, refine: int = 0) -> dict | None:
    """The row of a case whose finished result is stored, else None (no compute).
    With refine > 0 an 'unresolved' stored result is not final: None (the worker
    reads it and refines it)."""
    if not service.enabled:
        return None
    try:
        _, results = service._stores()
        res = results.get(result_key(case)) if results is not None else None
    except Exception:
        return None
    if res is None or (refine > 0 and res.status == "unresolved"):
        return None
    return summary_row(dict(res.summary, cache_hit=True, cache_layer="result"))


# ------------------------------------------------------------------ executors


class _Backend:
    """submit/cancel/result over concurrent.futures or distributed futures."""

    def __init__(self, executor, owned_close=None, n_workers=1, kind="futures"):
        self.executor = executor
        self.owned_close = owned_close
        self.n_workers = max(1, int(n_workers))
        self.kind = kind

    def submit(self, fn, *args):
        if self.kind == "distributed":
            return self.executor.submit(fn, *args, pure=False)
        return self.executor.submit(fn, *args)

    def cancel(self, futures) -> None:
        futures = list(futures)
        if not futures:
            return
        if self.kind == "distributed":
            try:
                self.executor.cancel(futures)
            except Exception:  # the client may be closing
                pass
        else:
            for f in futures:
                f.cancel()

    @staticmethod
    def ready(fut) -> bool:
        """Finished with a result or an error (not cancelled)."""
        if not fut.done():
            return False
        status = getattr(fut, "status", None)  # distributed.Future
        if status is not None:
            return status in ("finished", "error")
        return not fut.cancelled()

    def close(self, cancelled: bool = False) -> None:
        if self.owned_close is not None:
            self.owned_close(cancelled)


def _worker_init() -> None:
    """Workers of the local pool leave Ctrl-C to the parent, which cancels."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _cpu_count() -> int:
    return os.cpu_count() or 1


def _check_executor(executor) -> None:
    if isinstance(executor, str) and executor not in ("processes", "serial"):
        if "://" not in executor:
            raise ValueError(
                f"executor {executor!r}: expected 'processes', 'serial' or a "
                "scheduler address such as 'tcp://127.0.0.1:8786'"
            )


def _make_backend(executor, n_cells: int, max_workers: int | None):
    """(_Backend, numba threads per worker or None)."""
    if executor is None or executor == "processes":
        workers = max_workers or _cpu_count()
        workers = max(1, min(workers, n_cells))
        ctx = multiprocessing.get_context("spawn")
        pool = cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_worker_init
        )

        def close(cancelled):
            pool.shutdown(wait=not cancelled, cancel_futures=True)

        return _Backend(pool, close, workers), max(1, _cpu_count() // workers)
    if executor == "serial":
        pool = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="sweep")

        def close(cancelled):
            pool.shutdown(wait=not cancelled, cancel_futures=True)

        return _Backend(pool, close, 1), None
    if isinstance(executor, cf.Executor):
        n = getattr(executor, "_max_workers", None) or _cpu_count()
        return _Backend(executor, None, n), None
    if isinstance(executor, str):
        _check_executor(executor)
        import distributed

        client = distributed.Client(executor)

        def close(cancelled):
            client.close()

        return _Backend(client, close, _client_threads(client), "distributed"), None
    try:
        import distributed
    except ImportError:  # pragma: no cover - distributed is a dependency
        distributed = None
    if distributed is not None:
        if isinstance(executor, distributed.Client):
            n = _client_threads(executor)
            return _Backend(executor, None, n, "distributed"), None
        from distributed.deploy import Cluster

        if isinstance(executor, Cluster):
            client = distributed.Client(executor)

            def close(cancelled):
                client.close()

            n = _client_threads(client)
            return _Backend(client, close, n, "distributed"), None
    raise TypeError(
        f"unsupported executor {executor!r}: use None, 'processes', 'serial', a "
        "concurrent.futures.Executor, a scheduler address or a distributed.Client"
    )


def _client_threads(client) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:
        return 1


# ------------------------------------------------------------------ streaming


def _is_set(cancel) -> bool:
    if cancel is None:
        return False
    is_set = getattr(cancel, "is_set", None)
    return bool(is_set() if is_set is not None else cancel())


def _chunks(items: list, n: int) -> list[list]:
    if not items:
        return []
    n = max(1, min(n, len(items)))
    size = math.ceil(len(items) / n)
    return [items[i : i + size] for i in range(0, len(items), size)]


def iter_sweep(
    base_case: Case,
    axes: Mapping[str, Sequence],
    executor=None,
    service: SolverService | None = None,
    cancel=None,
    *,
    max_workers: int | None = None,
    limit: int | None = None,
    numba_threads: int | None = None,
    refine: int = 0,
) -> Iterator[tuple[tuple[int, ...], dict, dict]]:
    """Yield (index, values, row) for every cell as it finishes (any order).

    index: tuple of positions along the axes; values: {axis name: value}; row: the
    plain dict of `summary_row` (every metric in METRICS, 'status', 'message',
    'cache_layer': 'result'/'response'/None) -- for a failed or cancelled cell the
    metrics are NaN and 'status' says why ('invalid: ...', 'error: ...',
    'cancelled'). Every cell is yielded exactly once (cancelled ones last).

    cancel: a threading.Event (or a callable returning True) -- once set, nothing
    more is submitted, pending tasks are cancelled, finished cells are kept and the
    rest is yielded as 'cancelled'. max_workers: size of the local process pool
    (executor None). limit: run only the first `limit` cells in grid order (the
    others are not yielded). numba_threads: numba threads of each task (set in the
    task, `numba.set_num_threads`); default: CPUs // workers for the local pool,
    unchanged for other executors -- pass 1 for a Dask cluster with one worker per
    core (NUMBA_NUM_THREADS in the workers' environment only works if numba is
    not imported before it is set). refine: how often an 'unresolved' cell is
    rerun at the next finer resolution (`SolverService.solve`; row
    'refinements'). Closing the generator early cancels the rest.
    """
    axes = normalize_axes(axes)
    _check_executor(executor)
    service = SolverService() if service is None else service
    todo: list[tuple[tuple, dict, Case]] = []
    n_seen = 0
    for index, values, case in cells(base_case, axes):
        if limit is not None and n_seen >= limit:
            break
        n_seen += 1
        if isinstance(case, ParameterError):
            yield index, values, _error_row(case)
            continue
        row = _cached_row(service, case, refine)
        if row is not None:
            yield index, values, row
            continue
        todo.append((index, values, case))
    if not todo:
        return

    groups: OrderedDict[str, list] = OrderedDict()
    for item in todo:
        groups.setdefault(track_group_key(item[2]), []).append(item)
    # a task: (list of cells, followers released when it finishes)
    if service.enabled:
        ready = deque((g[:1], g[1:]) for g in groups.values())
    else:
        ready = deque((g, []) for g in groups.values())

    backend = None
    inflight: dict = {}
    finished: set = set()
    done_q: queue.Queue = queue.Queue()
    cancelled = False
    try:
        backend, auto_threads = _make_backend(executor, len(todo), max_workers)
        if numba_threads is None:
            numba_threads = auto_threads
        config = service_config(service, numba_threads, refine)
        max_inflight = 2 * backend.n_workers

        def emit(task, rows):
            for (index, values, _), row in zip(task, rows, strict=True):
                finished.add(index)
                yield index, values, row

        def collect(fut):
            task, followers = inflight.pop(fut)
            try:  # a lost worker, an unpicklable result, a worker's Ctrl-C...
                exc = fut.exception()
                if exc is None:
                    rows = fut.result()
                    if not isinstance(rows, list) or len(rows) != len(task):
                        raise RuntimeError(f"the task returned {rows!r}")
            except Exception as err:
                exc = err
            if exc is not None:
                rows = [_error_row(exc)] * len(task)
            if followers:
                for chunk in reversed(_chunks(followers, backend.n_workers)):
                    ready.appendleft((chunk, []))
            return task, rows

        while ready or inflight:
            if _is_set(cancel):
                cancelled = True
                break
            while ready and len(inflight) < max_inflight:
                task, followers = ready.popleft()
                try:
                    fut = backend.submit(run_cases, config, [c for _, _, c in task])
                except Exception as exc:  # e.g. a broken pool: record, go on
                    yield from emit(task, [_error_row(exc)] * len(task))
                    for chunk in _chunks(followers, backend.n_workers):
                        ready.append((chunk, []))
                    continue
                inflight[fut] = (task, followers)
                fut.add_done_callback(done_q.put)
            try:
                fut = done_q.get(timeout=POLL_S)
            except queue.Empty:
                continue
            if fut not in inflight:
                continue
            yield from emit(*collect(fut))
        if cancelled:
            backend.cancel(list(inflight))
            for fut in [f for f in inflight if backend.ready(f)]:
                task, rows = collect(fut)
                ready.clear()  # collect() may release followers: they are not run
                yield from emit(task, rows)
    except BaseException:  # closed early (GeneratorExit), KeyboardInterrupt, ...
        cancelled = True
        raise
    finally:
        if backend is not None:
            if cancelled:
                backend.cancel(list(inflight))
            backend.close(cancelled)
    for index, values, _ in todo:
        if index not in finished:
            yield index, values, _nan_row(CANCELLED, "the sweep was cancelled")


# ------------------------------------------------------------------ Dataset


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


def case_to_json(case: Case) -> str:
    return json.dumps(_jsonable(case.canonical()), sort_keys=True)


def case_from_json(text: str) -> Case:
    """The Case stored in a sweep's 'base_case' attribute."""
    d = json.loads(text)
    tr = dict(d["transition"])
    if tr.get("profile") is not None:
        tr["profile"] = tuple(tuple(a) for a in tr["profile"])
    num = dict(d["numerics"])
    num["substeps"] = int(num["substeps"])
    rail = dict(d.get("rail", {}))
    if rail.get("rail_profile") is not None:
        rail["rail_profile"] = tuple(tuple(a) for a in rail["rail_profile"])
    return Case(
        track=Track(**d["track"]),
        transition=Transition(**tr),
        vehicle=Vehicle(**d["vehicle"]),
        numerics=Numerics(**num),
        rail=RailGeometry(**rail),
    )


def sweep(
    base_case: Case,
    axes: Mapping[str, Sequence],
    metrics=DEFAULT_METRICS,
    executor=None,
    service: SolverService | None = None,
    on_result=None,
    cancel=None,
    *,
    max_workers: int | None = None,
    numba_threads: int | None = None,
    refine: int = 0,
):
    """Run the product grid of `axes` on `base_case` -> xarray.Dataset.

    axes: {name: 1-D values}, names are Case field names or aliases (AXIS_INFO,
    'v-ratio', 'mass'); dims follow their order. metrics: names from METRICS.
    on_result(index, values, row) is called for every cell as it finishes (see
    `iter_sweep` for row, executor, cancel, max_workers and numba_threads).
    refine > 0: an 'unresolved' cell is rerun up to `refine` times at the next
    finer resolution (dx halved, f_max doubled); the Dataset then has the
    variable 'refinements' (per cell, 0 where the asked resolution was kept).
    """
    import xarray as xr

    axes = normalize_axes(axes)
    metrics = normalize_metrics(metrics)
    service = SolverService() if service is None else service
    shape = tuple(len(v) for v in axes.values())
    data = {m: np.full(shape, np.nan) for m in metrics}
    status = np.full(shape, "", dtype=object)
    message = np.full(shape, "", dtype=object)
    refinements = np.zeros(shape, dtype=np.int64)
    t0 = time.perf_counter()
    for index, values, row in iter_sweep(
        base_case,
        axes,
        executor,
        service,
        cancel,
        max_workers=max_workers,
        numba_threads=numba_threads,
        refine=refine,
    ):
        for m in metrics:
            data[m][index] = row[m]
        status[index] = row["status"]
        message[index] = row["message"]
        refinements[index] = row.get("refinements", 0)
        if on_result is not None:
            on_result(index, values, row)
    elapsed = time.perf_counter() - t0

    dims = tuple(axes)
    coords = {}
    for name, values in axes.items():
        units, long_name = AXIS_INFO[name]
        attrs = {"long_name": long_name}
        if units:
            attrs["units"] = units
        vals = values.astype(str) if name in TEXT_AXES else values
        coords[name] = xr.Variable((name,), vals, attrs)
    variables = {}
    for m in metrics:
        units, long_name, _ = METRICS[m]
        variables[m] = xr.Variable(
            dims, data[m], {"units": units, "long_name": long_name}
        )
    variables["status"] = xr.Variable(
        dims,
        status.astype(str),
        {
            "long_name": "status of the run",
            "description": "ok, unsettled, unstable, unresolved, diverged (the "
            "solver's status), 'invalid: <message>', 'error: <message>' or "
            "'cancelled'; the metrics are NaN where a run failed",
        },
    )
    variables["message"] = xr.Variable(
        dims, message.astype(str), {"long_name": "status message of the run"}
    )
    if refine:
        variables["refinements"] = xr.Variable(
            dims,
            refinements,
            {
                "long_name": "refinements of the cell's resolution",
                "description": "k: the cell was 'unresolved' at the base case's "
                "resolution and was rerun at dx / 2**k and f_max * 2**k",
            },
        )
    attrs = {
        "title": "transzone parameter sweep",
        "base_case": case_to_json(base_case),
        "solver_version": SOLVER_VERSION,
        "refine": int(refine),
        "axes": json.dumps(list(dims)),
        "metrics": json.dumps(list(metrics)),
        **status_counts(status.ravel().tolist()),
        "elapsed_s": float(elapsed),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    return xr.Dataset(variables, coords=coords, attrs=attrs)


def status_kind(status: str) -> str:
    """'ok', 'not_ok' (a solver status), 'invalid', 'error' or 'cancelled'."""
    status = str(status)
    if status == "ok":
        return "ok"
    if status == CANCELLED:
        return "cancelled"
    for kind in ("invalid", "error"):
        if status.startswith(kind + ":"):
            return kind
    return "not_ok"


def status_counts(statuses) -> dict:
    """{'cells', 'ok', 'not_ok', 'invalid', 'error', 'cancelled'} counts."""
    counts = dict.fromkeys(("ok", "not_ok", "invalid", "error", "cancelled"), 0)
    n = 0
    for st in statuses:
        counts[status_kind(st)] += 1
        n += 1
    return {"cells": n, **counts}


def sweep_to_file(ds, path) -> None:
    """Write a sweep: '.nc' NetCDF3 (scipy engine) or '.csv' tidy table.

    In the NetCDF file the string variables (status, message, a direction axis) are
    fixed-width char arrays (xarray's encoding, UTF-8), which `load_sweep` (or
    xarray.open_dataset(path, engine='scipy')) decodes back to str. The CSV has one
    row per cell: the axis columns (in dim order), the metrics, status, message.
    """
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".nc":
        out = ds.copy()
        out.attrs = {k: _attr(v) for k, v in ds.attrs.items()}
        out.to_netcdf(path, engine="scipy")
    elif suffix == ".csv":
        sweep_table(ds).to_csv(path, index=False)
    else:
        raise ValueError(f"cannot write {path!r}: the suffix must be .nc or .csv")


def _attr(v):
    if isinstance(v, bool):
        return int(v)
    if v is None:
        return ""
    return v


def sweep_table(ds):
    """pandas.DataFrame with one row per cell: axes, metrics, status, message."""
    dims = list(ds.sizes)
    names = [v for v in ds.data_vars if v not in ("status", "message")]
    names += [v for v in ("status", "message") if v in ds.data_vars]
    df = ds[names].to_dataframe().reset_index()
    return df[dims + names]


def load_sweep(path):
    """A sweep Dataset back from sweep_to_file's .nc or .csv (strings as str)."""
    import xarray as xr

    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".nc":
        with xr.open_dataset(path, engine="scipy", decode_timedelta=False) as ds:
            return ds.load()
    if suffix == ".csv":
        import pandas as pd

        # the floats written are read back bit for bit: pandas < 3 parses with a
        # faster, inexact default unless asked (pandas 3 is exact, and deprecates
        # the option)
        major = int(pd.__version__.split(".")[0])
        exact = {"float_precision": "round_trip"} if major < 3 else {}
        df = pd.read_csv(path, keep_default_na=False, na_values=[""], **exact)
        dims = [c for c in df.columns if c in AXIS_INFO]
        for col in ("status", "message"):
            if col in df:
                df[col] = df[col].fillna("").astype(str)
        return xr.Dataset.from_dataframe(df.set_index(dims))
    raise ValueError(f"cannot read {path!r}: the suffix must be .nc or .csv")


__all__ = [
    "AXIS_INFO",
    "AXIS_NAMES",
    "DEFAULT_METRICS",
    "METRICS",
    "SweepError",
    "axis_name",
    "case_from_json",
    "check_axes",
    "iter_sweep",
    "load_sweep",
    "run_cases",
    "status_counts",
    "status_kind",
    "sweep",
    "sweep_table",
    "sweep_to_file",
]
