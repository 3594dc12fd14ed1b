"""Geometry of docs/model.md §1–§2 against independently computed values."""

import math

import numpy as np
import pytest

from gearviz.errors import InputError
from gearviz.geometry import GearPair, derive, involute


def test_default_pair_matches_the_independent_figures():
    g = derive()
    assert g.contact_ratio == pytest.approx(1.602, abs=1e-3)
    assert g.contact_ratio == pytest.approx(1.6022, abs=1e-4)
    assert g.pinion.pitch_height * 1e3 == pytest.approx(4.043, abs=1e-3)
    assert g.pinion.tip_height * 1e3 == pytest.approx(7.329, abs=1e-3)
    # radii derived from Z, m, α0 (docs/model.md §1.1, Resolved)
    assert g.pinion.Rb == pytest.approx(0.0032 * 19 / 2 * math.cos(math.radians(20)))
    assert g.gear.Rr == pytest.approx(0.0032 * (31 - 2.5) / 2)


def test_involute_and_alpha2():
    a0 = math.radians(20)
    assert involute(a0) == pytest.approx(0.014904383867336446)
    assert derive().pinion.alpha2 == pytest.approx(math.pi / 38 + involute(a0))


def test_alpha_of_x_inverts_x_of_alpha():
    t = derive().pinion
    a = np.linspace(-0.4, t.alpha2 - 1e-3, 50)
    np.testing.assert_allclose(t.alpha_of_x(t.x_of_alpha(a)), a, atol=1e-12)


def test_section_is_monotone_and_thins_towards_the_tip():
    t = derive().pinion
    a = np.linspace(-0.5, t.alpha2, 200)
    assert np.all(np.diff(t.X(a)) < 0)  # dX/dα = −Rb(α2 − α)cos α < 0
    tipward = np.linspace(-0.5, 0.0, 100)  # dh/dα = −Rb(α2 − α) sin α > 0 for α < 0
    assert np.all(np.diff(t.h(tipward)) > 0)


def test_contact_ratio_from_an_independent_formula():
    # textbook: ε = (sqrt(Ra1²−Rb1²) + sqrt(Ra2²−Rb2²) − (R1+R2) sin α0) / (π m cos α0)
    m, a0 = 3.2e-3, math.radians(20)
    R1, R2 = m * 19 / 2, m * 31 / 2
    eps = (math.sqrt((R1 + m) ** 2 - (R1 * math.cos(a0)) ** 2) + math.sqrt((R2 + m) ** 2 - (R2 * math.cos(a0)) ** 2)
           - (R1 + R2) * math.sin(a0)) / (math.pi * m * math.cos(a0))
    assert derive().contact_ratio == pytest.approx(eps, rel=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    (dict(Z1=19.5), "Z1"),                       # non-integer teeth
    (dict(Z2=5), "Z2"),                          # too few teeth
    (dict(Z2=60), "Z2"),                         # root circle above base circle
    (dict(module_mm=-1.0), "module_mm"),         # non-positive size
    (dict(face_width_mm=0.0), "face_width_mm"),
    (dict(youngs_modulus_gpa=float("nan")), "youngs_modulus_gpa"),
    (dict(poisson=0.6), "poisson"),
    (dict(Z1=8, Z2=8, pressure_angle_deg=20), "Z1"),   # interference / contact-ratio failure
    (dict(pressure_angle_deg=14.5, Z1=40, Z2=41), "contact_ratio")  # ε = 2.06,
])
def test_impossible_pairs_name_the_field(kwargs, field):
    with pytest.raises(InputError) as e:
        derive(**kwargs)
    assert e.value.field == field
    assert field in str(e.value)


def test_param_class_bounds_and_geometry():
    p = GearPair()
    assert p.geometry() == derive()
    with pytest.raises(ValueError, match="Z1"):
        p.Z1 = 3


def test_derive_defaults_are_the_schemas():
    """One schema: derive()'s keyword defaults are GearPair's parameter defaults."""
    import inspect

    sig = inspect.signature(derive).parameters
    names = [n for n in GearPair.param if n != "name"]
    assert list(sig) == names
    assert {n: sig[n].default for n in names} == {n: GearPair.param[n].default for n in names}
