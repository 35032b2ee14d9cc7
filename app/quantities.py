"""What a case's fields and a run's metrics are, as users read them: names,
labels, units, display scales and the ranges the dashboard offers.

Below the figures, the web app and the command line, which all show these:
`QUANTITIES` is the one place where labels and units live, `SLIDER_RANGES` the one
place where the dashboard's slider bounds live (the widget model
`app.web.state.CaseControls` takes its bounds from it, the sweep figures clip their
cells to it). No plotting or UI import.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

# The sliders' ranges [SI]: field -> (low, high). The other case fields carry no
# range here: the solver validates them (solver.params) and its message is what
# the user reads.
SLIDER_RANGES: dict[str, tuple[float, float]] = {
    "p": (1.0, 20.0),
    "v_ratio": (0.1, 1.2),
    "lt": (0.0, 10.0),
    "M": (100.0, 2000.0),
    "structure_length": (0.0, 1000.0),  # its slider shows 0-100 m
}


# m: the structure of a bridge chosen without its length (CLI and dashboard)
DEFAULT_STRUCTURE_LENGTH = 20.0


@dataclass(frozen=True)
class Quantity:
    """How a sweep axis or metric is shown: label, unit, SI -> display scale,
    legend template (for a line per value) and hover format."""

    label: str
    unit: str = ""
    scale: float = 1.0
    legend: str = "{name} = {value:g}"
    fmt: str = "{0.000}"
    short: str = ""  # symbol for a colour bar's title; the label if empty

    def axis_label(self) -> str:
        return f"{self.label} [{self.unit or '-'}]"

    def bar_label(self) -> str:
        """'Q_max / Q0 [-]': short enough for a colour bar beside a plot."""
        return f"{self.short or self.label} [{self.unit or '-'}]"


# name -> Quantity: every sweep axis the paper varies and every metric of
# cache.sweep.METRICS; other axes fall back to cache.sweep.AXIS_INFO.
QUANTITIES: dict[str, Quantity] = {
    "p": Quantity("stiffness ratio p", "", legend="p = {value:g}", fmt="{0.00}"),
    "v_ratio": Quantity(
        "velocity v / c_ph,min",
        "",
        legend="v = {value:.2f} c_ph,min",
        fmt="{0.000}",
    ),
    "lt": Quantity("transition length l_t", "m", legend="l_t = {value:g} m"),
    "M": Quantity("wheel mass M", "kg", legend="M = {value:g} kg", fmt="{0.0}"),
    "Q0": Quantity("dead load Q0", "kN", 1e-3, "Q0 = {value:g} kN", "{0.0}"),
    "structure_length": Quantity(
        "structure length L_s", "m", legend="L_s = {value:g} m", fmt="{0.0}"
    ),
    "dip_depth": Quantity(
        "rail dip depth", "m", legend="dip = {value:g} m", fmt="{0.00000}"
    ),
    "x_tc": Quantity("transition centre x_tc", "m", legend="x_tc = {value:g} m"),
    "zeta": Quantity("damping ratio zeta", "", legend="zeta = {value:g}"),
    "k_soft": Quantity(
        "soft foundation stiffness k", "MN/m^2", 1e-6, "k = {value:g} MN/m^2", "{0.0}"
    ),
    "dx": Quantity("grid step dx", "m", legend="dx = {value:g} m", fmt="{0.000}"),
    "f_max": Quantity(
        "truncation frequency f_max", "kHz", 1e-3, "f_max = {value:g} kHz", "{0.0}"
    ),
    "q_max_ratio": Quantity(
        "maximum contact force Q_max / Q0", "", fmt="{0.0000}", short="Q_max / Q0"
    ),
    "q_min_ratio": Quantity(
        "minimum contact force Q_min / Q0", "", fmt="{0.0000}", short="Q_min / Q0"
    ),
    "contact_loss_duration": Quantity(
        "total loss-of-contact time", "ms", 1e3, fmt="{0.000}", short="loss of contact"
    ),
    "contact_loss_events": Quantity(
        "loss-of-contact events", "", fmt="{0}", short="events"
    ),
    "energy_difference": Quantity(
        "difference in energy input E_osc - E_const",
        "J",
        fmt="{0.00}",
        short="E_osc - E_const",
    ),
    "speed": Quantity("speed v", "m/s", fmt="{0.0}", short="v"),
    "domain_length": Quantity("computational length L", "m", fmt="{0.00}", short="L"),
    "elapsed_s": Quantity("run time", "s", fmt="{0.00}"),
}


def quantity(name: str) -> Quantity:
    """The Quantity of an axis or metric (units from cache.sweep for others)."""
    if name in QUANTITIES:
        return QUANTITIES[name]
    from cache.sweep import AXIS_INFO, METRICS

    if name in METRICS:
        units, long_name, _ = METRICS[name]
    else:
        units, long_name = AXIS_INFO.get(name, ("", name))
    unit = "" if units in ("1", "") else units
    return Quantity(long_name, unit, legend=f"{name} = {{value:g}}")


def axis_label(name: str) -> str:
    """'transition length l_t [m]' for 'lt'."""
    return quantity(name).axis_label()


def legend_label(name: str, value) -> str:
    """'v = 0.50 c_ph,min' for ('v_ratio', 0.5)."""
    q = quantity(name)
    if isinstance(value, str):
        return str(value)
    return q.legend.format(name=name, value=float(value) * q.scale)


def valid_range(name: str) -> tuple[float, float]:
    """(low, high) of axis `name` in display units: its SLIDER_RANGES entry (e.g.
    l_t >= 0 m, p >= 1), +-inf where it has none (the advanced fields, which the
    solver validates)."""
    lo, hi = SLIDER_RANGES.get(name, (None, None))
    scale = quantity(name).scale
    return (
        -math.inf if lo is None else lo * scale,
        math.inf if hi is None else hi * scale,
    )


def valid_ranges(names: Sequence[str]) -> dict[str, tuple[float, float]]:
    """{name: valid_range(name)}: the `limits` the dashboard and export use."""
    return {n: valid_range(n) for n in names}


__all__ = [
    "QUANTITIES",
    "SLIDER_RANGES",
    "Quantity",
    "axis_label",
    "legend_label",
    "quantity",
    "valid_range",
    "valid_ranges",
]
