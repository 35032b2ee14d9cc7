"""Named vehicles with published values, as the share over one wheel on one rail.

The beam is one rail, so a vehicle enters as what rests on one of its wheels: the
wheel (half a wheelset), the bogie frame's share (half of the frame's half on this
rail: a quarter of the frame) on the primary suspension of that wheel, and the car
body's share (an eighth of the body: two bogies, two wheels per bogie and rail)
on half of the secondary suspension of its bogie on this rail. The static wheel
load is their weight, Q0 = g (M + m_bogie + m_body). Hertz constant: Table 1's.

Sources (numbers used as facts, each named with its origin):

- `one-mass`: the paper's loaded one-mass oscillator (Table 1).
- `coach`: the Dutch double-deck intercity coach (VIRM) as Deltares' ROSE ships it
  (github.com/PlatypusBytes/ROSE, rose/pre_process/default_trains.py,
  `set_double_dekker_train`, commit b92ff30, 2026): per rail, car body 25 000 kg
  on 2 bogies with a secondary of 2708 kN/m and 64 kN s/m each, bogie 3000 kg on
  a primary of 4800 kN/m and 0.25 kN s/m per wheel, wheel 1500 kg.
- `coach-bogie`: the same coach's bogie with both of its wheels on the rail
  (wheelbase 2.5 m, the frame's pitch inertia 155 kg m^2 per rail, as ROSE
  gives them), half the car body over it.
- `coach-car`: the whole coach, two such bogies whose centres are 19.9 m apart
  and the car body's bounce and pitch (64 400 kg m^2 per rail, ROSE's).
- `high-speed`: an intermediate coach (2, 3, 6, 7) of the AVE S-103 (Siemens
  Velaro E / ICE3) after J. M. Goicolea, "Simplified mechanical description of AVE
  S-103 - ICE3 Velaro E high speed train", Universidad Politecnica de Madrid
  (2014), https://oa.upm.es/43946/: body 47 800 kg, bogies 3500 kg, wheelsets
  1800 kg, primary 1200 kN/m and 10 kN s/m per axle box, secondary 350 kN/m and
  20 kN s/m per air spring (two axle boxes per wheelset and two air springs per
  bogie: one of each per rail).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .params import ParameterError, Vehicle

G = 9.81  # m/s^2

# Deltares ROSE's double-deck coach (VIRM), one rail's share, as ROSE gives it
# (source in the module docstring): wheel m_w, bogie frame m_b and its pitch
# inertia I_b, car body m_c and I_c [kg, kg m^2]; primary k_p, c_p per wheel and
# secondary k_s, c_s per bogie [N/m, N s/m]; half wheelbase a and half the
# distance between the bogie centres b [m] (`suspension.car_model`'s arguments).
ROSE_COACH = dict(
    m_w=1500.0,
    m_b=3000.0,
    I_b=155.0,
    m_c=25000.0,
    I_c=64.4e3,
    k_p=4.8e6,
    c_p=250.0,
    k_s=2.708e6,
    c_s=64e3,
    a=1.25,
    b=9.95,
)
# one of its bogies with half the car body (`suspension.bogie_model`'s arguments)
COACH_BOGIE = {
    **{k: v for k, v in ROSE_COACH.items() if k not in ("I_c", "b")},
    "m_c": ROSE_COACH["m_c"] / 2,
}


@dataclass(frozen=True)
class Preset:
    """A named vehicle: `vehicle` (at Table 1's speed ratio), a one-line
    description and its source."""

    name: str
    vehicle: Vehicle
    description: str
    source: str


def _share(wheel, bogie_share, body_share, k_p, c_p, k_s, c_s) -> Vehicle:
    """The Vehicle over one wheel from its per-wheel shares [kg, N/m, N s/m]."""
    return Vehicle(
        M=wheel,
        Q0=G * (wheel + bogie_share + body_share),
        m_bogie=bogie_share,
        k_primary=k_p,
        c_primary=c_p,
        m_body=body_share,
        k_secondary=k_s,
        c_secondary=c_s,
    )


PRESETS = {
    p.name: p
    for p in (
        Preset(
            "one-mass",
            Vehicle(),
            "the paper's loaded one-mass oscillator: 750 kg under 80 kN",
            "the paper, Table 1",
        ),
        Preset(
            "coach",
            # per rail: the body over 4 wheels, a bogie's secondary over its 2
            # wheels, the frame over 2 wheels
            _share(
                ROSE_COACH["m_w"],
                ROSE_COACH["m_b"] / 2,
                ROSE_COACH["m_c"] / 4,
                ROSE_COACH["k_p"],
                ROSE_COACH["c_p"],
                ROSE_COACH["k_s"] / 2,
                ROSE_COACH["c_s"] / 2,
            ),
            "double-deck intercity coach (VIRM), one wheel's share",
            "Deltares ROSE, rose/pre_process/default_trains.py "
            "(set_double_dekker_train)",
        ),
        Preset(
            "high-speed",
            # per rail: body 47 800/2 kg over 4 wheels, one air spring per bogie
            # (350 kN/m, 20 kN s/m) over 2 wheels; bogie 3500/2 kg over 2 wheels;
            # one axle box per wheel (1200 kN/m, 10 kN s/m); wheel 1800/2 kg
            _share(900.0, 1750.0 / 2, 23900.0 / 4, 1.2e6, 10e3, 350e3 / 2, 20e3 / 2),
            "high-speed intermediate coach (AVE S-103 / Velaro E), one wheel's share",
            "J. M. Goicolea (2014), Simplified mechanical description of AVE "
            "S-103 - ICE3 Velaro E, UPM, https://oa.upm.es/43946/",
        ),
    )
}


def _bogie(coach: Vehicle, wheelbase: float, I_bogie: float) -> Vehicle:
    """The one-wheel share `coach` with both wheels of its bogie on the rail
    (`params.Vehicle`: the frame's share 2 m_bogie pitches with I_bogie)."""
    return replace(coach, wheelbase=wheelbase, I_bogie=I_bogie)


PRESETS["coach-bogie"] = Preset(
    "coach-bogie",
    _bogie(PRESETS["coach"].vehicle, 2 * ROSE_COACH["a"], ROSE_COACH["I_b"]),
    "the coach's leading bogie: two wheels 2.5 m apart, the frame's bounce and "
    "pitch, half the car body",
    PRESETS["coach"].source,
)


PRESETS["coach-car"] = Preset(
    "coach-car",
    replace(
        PRESETS["coach-bogie"].vehicle,
        bogie_distance=2 * ROSE_COACH["b"],
        I_body=ROSE_COACH["I_c"],
    ),
    "the whole coach: two such bogies 19.9 m apart, four wheels, the car body's "
    "bounce and pitch",
    PRESETS["coach"].source,
)


def preset(name: str) -> Preset:
    """The preset called `name` (ParameterError naming the choices otherwise)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ParameterError(
            f"`vehicle` = {name!r} is not a preset; choose one of "
            f"{', '.join(PRESETS)} or give a JSON file.",
            "vehicle",
        ) from None
