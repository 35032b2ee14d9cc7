"""Parameter objects: Table 1 defaults, validation messages, canonical form."""

import dataclasses

import pytest

from solver.params import Numerics, ParameterError, Track, Transition, Vehicle


def test_table1_defaults():
    t, v = Track(), Vehicle()
    assert (t.EI, t.rho, t.k_soft, t.zeta) == (6.42e6, 268.33, 83.33e6, 0.25)
    assert (v.M, v.Q0, v.C_H) == (750.0, 80e3, 1.1864e11)
    assert Numerics().dx == 0.05 and Numerics().f_max == 8000.0


@pytest.mark.parametrize(
    "factory, field, value, words",
    [
        (Track, "EI", -1.0, ["`EI`", "N m^2", "range"]),
        (Track, "zeta", 2.0, ["`zeta`", "range"]),
        (Transition, "p", 0.5, ["`p`", "[1, 100]"]),
        (Transition, "lt", -0.1, ["`lt`", " m"]),
        (Transition, "direction", "sideways", ["`direction`", "soft-to-stiff"]),
        (Vehicle, "v_ratio", 0.0, ["`v_ratio`"]),
        (Vehicle, "M", float("nan"), ["`M`", "kg"]),
        (Numerics, "dx", 5.0, ["`dx`", " m"]),
        (Numerics, "f_max", 10.0, ["`f_max`", "Hz"]),
        (Numerics, "substeps", 1.5, ["`substeps`"]),
    ],
)
def test_invalid_values_name_the_parameter(factory, field, value, words):
    with pytest.raises(ParameterError) as exc:
        factory(**{field: value})
    for w in words:
        assert w in str(exc.value)


def test_transition_must_fit_in_domain():
    with pytest.raises(ParameterError, match="x_tc"):
        Transition(lt=4.0, x_tc=1.0)


def test_frozen_and_replace():
    v = Vehicle()
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.M = 1.0
    assert dataclasses.replace(v, M=500.0).M == 500.0


def test_canonical_is_stable_for_equal_values():
    a = Vehicle(M=750).canonical()
    b = Vehicle(M=750.0).canonical()
    assert a == b and list(a) == sorted(a)


def test_user_profile_validated():
    with pytest.raises(ParameterError, match="increasing"):
        Transition(profile=([0.0, 2.0, 1.0], [1e8, 2e8, 3e8]))
    tr = Transition(profile=([5.0, 6.0], [83.33e6, 4e8]))
    assert tr.profile[0] == (5.0, 6.0)
