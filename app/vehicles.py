"""A vehicle named on the command line: a preset's name or a JSON file.

A vehicle file is one JSON object whose keys are the fields of
`solver.params.Vehicle` in SI units, all optional except what a stage needs:

    {"M": 900, "m_bogie": 875, "k_primary": 1.2e6, "c_primary": 1e4,
     "m_body": 5975, "k_secondary": 1.75e5, "c_secondary": 1e4}

M [kg] wheel, Q0 [N] static wheel load (default: the weight of the masses,
9.81 (M + m_bogie + m_body)), C_H [N/m^1.5] Hertz constant, m_bogie [kg],
k_primary [N/m], c_primary [N s/m], m_body [kg], k_secondary [N/m],
c_secondary [N s/m]; a "name" and a "source" string may document it. The speed
is not part of the vehicle (--v-ratio).
"""

from __future__ import annotations

import json
import math
from dataclasses import fields, replace
from pathlib import Path

from solver.params import ParameterError, Vehicle
from solver.presets import G, PRESETS, preset

from .userfiles import UserFileError, read_text

MAX_FILE_BYTES = 1_000_000
TEXT_KEYS = ("name", "source")
NUMBER_KEYS = tuple(f.name for f in fields(Vehicle) if f.name != "v_ratio")


class VehicleFileError(UserFileError):
    """A vehicle file that cannot be used; the message names the file and key."""


def load_vehicle(spec: str) -> tuple[Vehicle, str]:
    """(Vehicle at the default speed, its name) for a preset name or a .json path."""
    if spec in PRESETS:
        return PRESETS[spec].vehicle, spec
    path = Path(spec)
    if path.suffix.lower() != ".json" and not path.exists():
        preset(spec)  # raises, naming the presets
    return vehicle_from_file(path), path.name


def vehicle_from_file(path: Path) -> Vehicle:
    """The Vehicle a JSON file describes (VehicleFileError naming file and key)."""
    where = f"vehicle file {str(path)!r}"
    try:
        data = json.loads(read_text(path, where, MAX_FILE_BYTES, "a vehicle file"))
    except UserFileError as exc:
        raise VehicleFileError(str(exc)) from None
    except json.JSONDecodeError as exc:
        raise VehicleFileError(
            f"{where} is not valid JSON: {exc.msg} at line {exc.lineno}, "
            f"column {exc.colno}"
        ) from None
    if not isinstance(data, dict):
        raise VehicleFileError(f"{where} must hold one JSON object {{...}}")
    unknown = sorted(set(data) - set(NUMBER_KEYS) - set(TEXT_KEYS))
    if unknown:
        raise VehicleFileError(
            f"{where}: unknown key {unknown[0]!r}; the keys are "
            f"{', '.join(NUMBER_KEYS + TEXT_KEYS)}"
        )
    values = {}
    for key in NUMBER_KEYS:
        if key not in data:
            continue
        val = data[key]
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise VehicleFileError(f"{where}: {key!r} must be a number, got {val!r}")
        if not math.isfinite(val):
            raise VehicleFileError(f"{where}: {key!r} must be finite, got {val!r}")
        values[key] = float(val)
    base = {k: v for k, v in values.items() if k != "Q0"}
    try:
        veh = Vehicle(**base)
        q0 = values.get("Q0", G * veh.total_mass)
        return replace(veh, Q0=q0)
    except ParameterError as exc:
        raise VehicleFileError(f"{where}: {exc}") from None
