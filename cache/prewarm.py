"""Fill the cache with the dashboard's slider grid: `prewarm(service)`.

The dashboard's sliders take the values below; every combination (both directions,
the default wheel) is run through `sweep.iter_sweep`, so that moving a slider is
served from the 'results' layer instead of a cold run:

    P_VALUES        stiffness ratio p [-]        1, 2, 3, 5, 7, 10, 15, 20
    V_RATIO_VALUES  v / c_ph,min of the soft side 0.1, 0.25, 0.5, 0.75, 0.9, 0.95,
                                                  1.0, 1.1, 1.2
    LT_VALUES       transition length lt [m]     0.1, 1, 2, 5, 10
    DIRECTION_VALUES                             soft-to-stiff, stiff-to-soft
    DEFAULT_M       wheel mass [kg]              750 (Q0 and C_H: Table 1)
    X_TC            transition centre [m]        19 (as `transzone solve`)

720 cases. Numerics: RESOLUTIONS['dashboard'], the dashboard's default, which is
the paper's (dx = 0.05 m, f_max = 8000 Hz, a few seconds per new track on two
cores), or 'draft' (dx = 0.1 m, f_max = 2000 Hz, about 5 times faster); the
length is automatic. The dashboard must build its cases with
`dashboard_case` so that they have the same cache keys. Depends on `solver` only.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field

from solver.params import DIRECTIONS, Numerics, Track, Transition, Vehicle

from .service import Case, SolverService
from .sweep import iter_sweep, normalize_axes, status_kind

P_VALUES = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0)
V_RATIO_VALUES = (0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 1.0, 1.1, 1.2)
LT_VALUES = (0.1, 1.0, 2.0, 5.0, 10.0)
DIRECTION_VALUES = DIRECTIONS
DEFAULT_M = 750.0
X_TC = 19.0

RESOLUTIONS: dict[str, Numerics] = {
    "dashboard": Numerics(dx=0.05, f_max=8000.0),  # as app.web.state's defaults
    "paper": Numerics(dx=0.05, f_max=8000.0),
    "draft": Numerics(dx=0.1, f_max=2000.0),
}


def dashboard_numerics(resolution="dashboard") -> Numerics:
    """Numerics of a resolution: a name of RESOLUTIONS, a Numerics, or a mapping
    of Numerics fields (e.g. {'dx': 0.1, 'f_max': 2000.0})."""
    if isinstance(resolution, Numerics):
        return resolution
    if isinstance(resolution, Mapping):
        return Numerics(**resolution)
    try:
        return RESOLUTIONS[resolution]
    except KeyError:
        raise ValueError(
            f"unknown resolution {resolution!r}; valid: {', '.join(RESOLUTIONS)}"
        ) from None


def dashboard_case(
    p: float = 5.0,
    v_ratio: float = 0.9,
    lt: float = 0.1,
    direction: str = "soft-to-stiff",
    M: float = DEFAULT_M,
    resolution="dashboard",
) -> Case:
    """The case of one slider position (the cache key the prewarm fills)."""
    return Case(
        track=Track(),
        transition=Transition(p=float(p), lt=float(lt), direction=direction, x_tc=X_TC),
        vehicle=Vehicle(v_ratio=float(v_ratio), M=float(M)),
        numerics=dashboard_numerics(resolution),
    )


@dataclass(frozen=True)
class Grid:
    """A base case and its axes (name -> values, outermost first)."""

    base: Case
    axes: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        n = 1
        for values in self.axes.values():
            n *= len(values)
        return n


def dashboard_grid(resolution="dashboard") -> Grid:
    """The slider grid (720 cases); direction outermost, v_ratio fastest."""
    return Grid(
        base=dashboard_case(resolution=resolution),
        axes={
            "direction": list(DIRECTION_VALUES),
            "p": list(P_VALUES),
            "lt": list(LT_VALUES),
            "v_ratio": list(V_RATIO_VALUES),
        },
    )


def prewarm(
    service: SolverService | None = None,
    grid=None,
    executor=None,
    progress=None,
    limit: int | None = None,
    *,
    max_workers: int | None = None,
    cancel=None,
) -> dict:
    """Run the grid (default: `dashboard_grid()`) so that the cache holds it.

    grid: a Grid, a resolution (see `dashboard_numerics`) for the slider grid at
    that resolution, or None. executor, max_workers, cancel: as `iter_sweep`.
    progress(done, total, row) is called after each case; limit runs only the first
    `limit` cases. Returns counts: cases (run), total (of the grid), computed
    (cold runs), from_response (only the march ran), cached (already stored),
    not_ok, invalid, error, cancelled and elapsed_s.
    """
    if service is None:
        service = SolverService()
    if not service.enabled:
        raise ValueError("prewarm needs the cache: the service has it disabled")
    if grid is None or not isinstance(grid, Grid):
        grid = dashboard_grid("dashboard" if grid is None else grid)
    axes = normalize_axes(grid.axes)
    total = grid.size if limit is None else min(grid.size, max(0, int(limit)))
    counts = dict.fromkeys(
        (
            "computed",
            "from_response",
            "cached",
            "ok",
            "not_ok",
            "invalid",
            "error",
            "cancelled",
        ),
        0,
    )
    t0 = time.perf_counter()
    done = 0
    for _, _, row in iter_sweep(
        grid.base,
        axes,
        executor=executor,
        service=service,
        cancel=cancel,
        max_workers=max_workers,
        limit=limit,
    ):
        done += 1
        kind = status_kind(row["status"])
        counts[kind] += 1
        if kind in ("ok", "not_ok"):
            layer = row.get("cache_layer")
            key = {"result": "cached", "response": "from_response"}.get(
                layer, "computed"
            )
            counts[key] += 1
        if progress is not None:
            progress(done, total, row)
    return {
        "cases": done,
        "total": grid.size,
        **counts,
        "elapsed_s": time.perf_counter() - t0,
        "directory": str(service.directory),
    }


__all__ = [
    "DEFAULT_M",
    "DIRECTION_VALUES",
    "LT_VALUES",
    "P_VALUES",
    "RESOLUTIONS",
    "V_RATIO_VALUES",
    "X_TC",
    "Grid",
    "dashboard_case",
    "dashboard_grid",
    "dashboard_numerics",
    "prewarm",
]
