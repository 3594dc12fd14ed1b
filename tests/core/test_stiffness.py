"""Potential-energy mesh stiffness (docs/model.md §4) against quad, the figures of docs/model.md §10 and invariants."""

import json

import numpy as np
import pytest

from gearviz.geometry import derive
from gearviz.pitting import Pit, PitLayout, preset_layout, tooth_pit_arrays
from gearviz.stiffness import (
    mean_healthy_stiffness,
    mesh_stiffness,
    reduction_table,
    sample_revolution,
    section_losses,
    tooth_compliance,
    tooth_compliance_quad,
)

G = derive()
SEVERE = preset_layout("severe", G)
MIXED = ((3.6e-3, 0.5e-3, 0.2e-3), (4.4e-3, 0.6e-3, 0.9e-3), (5.6e-3, 0.8e-3, 0.5e-3))
KEYS = {"healthy": (), "severe n": tooth_pit_arrays(SEVERE.teeth[3]), "severe n-2": tooth_pit_arrays(SEVERE.teeth[1]),
        "mixed depths": MIXED}


@pytest.mark.parametrize("name", list(KEYS))
@pytest.mark.parametrize("which", ["pinion", "gear"])
def test_fast_quadrature_matches_scipy_quad(name, which):
    key = KEYS[name] if which == "pinion" else ()
    tooth = G.pinion if which == "pinion" else G.gear
    s = np.linspace(G.s_start, G.s_end, 17)
    a1 = G.pinion_alpha1(s) if which == "pinion" else G.gear_alpha1(s)
    fast = tooth_compliance(tooth, G.E, G.nu, G.L, a1, key)
    for i, a in enumerate(a1):
        ref = tooth_compliance_quad(tooth, G.E, G.nu, G.L, a, key)
        for term in ("bending", "shear", "axial"):
            assert getattr(fast, term)[i] == pytest.approx(getattr(ref, term)[0], rel=1e-6), (term, i)


def test_eq7_is_the_single_depth_case_of_the_exact_second_moment():
    x = np.array([4.0e-3, 4.3e-3])
    h = np.array([2.2e-3, 2.1e-3])
    L, d = 38.1e-3, 1e-3
    pits = ((4.0e-3, 1e-3, d), (4.1e-3, 1e-3, d))
    dL, dA, dI = section_losses(x, h, L, pits)
    A = 2 * h * L
    eq7 = dL * d**3 / 12 + A * dA * (h - d / 2) ** 2 / (A - dA)
    np.testing.assert_allclose(dI, eq7, rtol=1e-13)
    # independent: second moment of the remaining section by direct integration over thickness
    y = np.linspace(-h[0], h[0], 400001)
    w = np.where(y > h[0] - d, L - dL[0], L)
    yc = np.trapezoid(w * y, y) / np.trapezoid(w, y)
    I_rem = np.trapezoid(w * (y - yc) ** 2, y)
    assert L * (2 * h[0]) ** 3 / 12 - I_rem == pytest.approx(dI[0], rel=1e-6)


def test_healthy_mesh_stiffness_matches_the_independent_figures():
    th = sample_revolution(512, G)
    k = mesh_stiffness(G)(th)
    assert k.max() == pytest.approx(1.860e9, rel=0.01)
    assert k.min() == pytest.approx(1.116e9, rel=0.01)
    assert mean_healthy_stiffness(G) == pytest.approx(1.557e9, rel=0.005)
    # double-pair zone first in each period, of length (ε − 1)·2π/19
    two = mesh_stiffness(G).contributions(th)[1] > 0
    assert two.mean() == pytest.approx(G.contact_ratio - 1, abs=2e-3)


def _table(level):
    return reduction_table(mesh_stiffness(G, preset_layout(level, G)), mesh_stiffness(G))


def test_slight_column_of_table2_within_half_a_point():
    paper_double = [0, 0, 0.18, 1.04, 1.57, 0.40, 0, 0]
    paper_single = [0, 0, 2.86, 11.61, 2.87, 0, 0, 0]
    t = _table("slight")
    np.testing.assert_allclose(t.double, paper_double, atol=0.5)
    np.testing.assert_allclose(t.single, paper_single, atol=0.5)
    # and an independent faithful implementation's figures to 0.02
    np.testing.assert_allclose(t.double[2:6], [0.17, 1.01, 1.52, 0.39], atol=0.02)
    np.testing.assert_allclose(t.single[2:5], [2.97, 12.07, 2.97], atol=0.02)


@pytest.mark.parametrize("level, zero_double, zero_single", [
    ("slight", [0, 1, 6, 7], [0, 1, 5, 6, 7]),
    ("moderate", [0, 7], [0, 6, 7]),
    ("severe", [], [7]),
])
def test_table2_structure_of_every_level(level, zero_double, zero_single):
    t = _table(level)
    d, s = np.array(t.double), np.array(t.single)
    assert np.all(d[zero_double] < 1e-9) and np.all(s[zero_single] < 1e-9)
    assert np.all(np.delete(d, zero_double) > 0.05) and np.all(np.delete(s, zero_single) > 0.5)
    # the largest reduction sits in the single-pair part of tooth n (period 4)
    assert s.argmax() == 3 or s[3] == pytest.approx(s.max())
    assert s.max() > d.max()


def test_damage_grows_with_level():
    totals = [sum(_table(lvl).single) + sum(_table(lvl).double) for lvl in ("slight", "moderate", "severe")]
    assert totals[0] < totals[1] < totals[2]


def test_no_pits_gives_exactly_the_healthy_stiffness():
    th = sample_revolution(64, G)
    np.testing.assert_array_equal(mesh_stiffness(G, PitLayout.healthy(19))(th), mesh_stiffness(G)(th))


def test_adding_a_pit_never_raises_stiffness():
    th = sample_revolution(64, G)
    rng = np.random.default_rng(1)
    lay = PitLayout.healthy(19)
    prev = mesh_stiffness(G, lay)(th)
    pits = []
    for _ in range(6):
        pits.append(Pit(u_mm=rng.uniform(3.0, 6.0), z_mm=3 + 6 * len(pits), radius_mm=rng.uniform(0.3, 1.0),
                        depth_mm=rng.uniform(0.1, 0.8)))
        lay = lay.with_tooth(9, pits)
        k = mesh_stiffness(G, lay)(th)
        assert np.all(k <= prev + 1e-6)
        assert np.any(k < prev - 1.0)
        prev = k


def test_a_pit_only_changes_stiffness_where_its_tooth_is_in_contact():
    th = sample_revolution(64, G)
    j = 11
    lay = PitLayout.healthy(19).with_tooth(j, [Pit(4.5, 19.0, 1.0, 0.8)])
    ms = mesh_stiffness(G, lay)
    diff = ms(th) != mesh_stiffness(G)(th)
    _, _, new, old = ms.contributions(th)
    contact = (new == j) | (old == j)
    assert np.any(diff)
    assert not np.any(diff & ~contact)


def test_jump_angles_are_contact_changes():
    ms = mesh_stiffness(G)
    jumps = ms.jump_angles
    assert len(jumps) == 38
    eps = 1e-9
    assert np.all(np.abs(ms(jumps + eps) - ms(jumps - eps)) > 1e8)


def test_cli_table2_json(capsys):
    from gearviz.cli import main
    assert main(["table2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["slight", "moderate", "severe"]
    for level in out.values():
        assert set(level) == {"double", "single"} and all(len(v) == 8 for v in level.values())
    np.testing.assert_allclose(out["slight"]["single"][3], 12.07, atol=0.02)
