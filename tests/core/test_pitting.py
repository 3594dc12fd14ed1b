"""Pits, layouts, presets and their validation (docs/model.md §3)."""

import math

import pytest

from gearviz.errors import InputError
from gearviz.geometry import derive
from gearviz.pitting import (
    LEVELS,
    Pit,
    PitLayout,
    flank_area_mm2,
    pitted_area_fraction,
    preset_layout,
    validate_layout,
)

G = derive()


@pytest.mark.parametrize("level, counts", [
    ("slight", {2: 3, 3: 9, 4: 3}),
    ("moderate", {1: 3, 2: 9, 3: 18, 4: 9, 5: 3}),
    ("severe", {0: 3, 1: 9, 2: 18, 3: 36, 4: 18, 5: 9, 6: 3}),
])
def test_presets_follow_the_spec_table(level, counts):
    lay = validate_layout(preset_layout(level, G), G)
    assert {j: len(p) for j, p in enumerate(lay.teeth) if p} == counts


def test_preset_rows_centred_on_pitch_line_and_face():
    lay = preset_layout("severe", G)
    pitch = G.pinion.pitch_height * 1e3
    row = lay.teeth[2]
    assert all(p.u_mm == pytest.approx(pitch) for p in row)
    assert sum(p.z_mm for p in row) / len(row) == pytest.approx(38.1 / 2)
    heights = sorted({round(p.u_mm, 9) for p in lay.teeth[3]})
    assert heights == pytest.approx([pitch, pitch + 2.0])


def test_most_damaged_tooth_is_selectable_and_wraps():
    lay = preset_layout("slight", G, n=0)
    assert [len(lay.teeth[j]) for j in (18, 0, 1)] == [3, 9, 3]


def test_area_fractions_match_spec():
    frac = {lvl: pitted_area_fraction(preset_layout(lvl, G)).max() for lvl in LEVELS}
    assert frac["perfect"] == 0
    assert frac["slight"] == pytest.approx(0.146, abs=5e-4)
    assert frac["moderate"] == pytest.approx(0.292, abs=1e-3)
    assert frac["severe"] == pytest.approx(0.584, abs=1.5e-3)  # paper rounds 36π/194 = 58.3 % to 58.4 %
    assert pitted_area_fraction(preset_layout("slight", G))[2] == pytest.approx(3 * math.pi / 194)
    assert flank_area_mm2(G) == pytest.approx((7.329 - 2.178) * 38.1, rel=1e-3)


def test_json_round_trip():
    lay = preset_layout("severe", G)
    back = PitLayout.from_json(lay.to_json())
    assert back == lay and back.name == "severe"
    custom = PitLayout.healthy(19).with_tooth(7, [Pit(4.5, 10.0, 0.7, 0.3), Pit(3.2, 30.0, 0.5, 0.2)])
    assert PitLayout.from_json(custom.to_json()) == custom


def _one(pit: Pit, tooth: int = 5) -> PitLayout:
    return PitLayout.healthy(19).with_tooth(tooth, [pit])


@pytest.mark.parametrize("layout, field", [
    (_one(Pit(4.0, 10.0, 0.0, 1.0)), "tooth[5].pit[0].radius_mm"),          # zero radius
    (_one(Pit(4.0, 10.0, 1.0, -0.5)), "tooth[5].pit[0].depth_mm"),          # negative depth
    (_one(Pit(4.0, 0.5, 1.0, 1.0)), "tooth[5].pit[0].z_mm"),                # off the face (left)
    (_one(Pit(4.0, 37.6, 1.0, 1.0)), "tooth[5].pit[0].z_mm"),               # off the face (right)
    (_one(Pit(2.5, 10.0, 1.0, 1.0)), "tooth[5].pit[0].u_mm"),               # below the base circle
    (_one(Pit(6.8, 10.0, 1.0, 1.0)), "tooth[5].pit[0].u_mm"),               # beyond the tip
    (_one(Pit(5.5, 10.0, 1.0, 3.2)), "tooth[5].pit[0].depth_mm"),           # cuts through the tooth
    (PitLayout.healthy(19).with_tooth(1, [Pit(4.0, 10, 1, 1), Pit(4.5, 11, 1, 1)]), "tooth[1].pit[1]"),  # overlap
    (PitLayout.healthy(17), "layout"),                                       # wrong number of teeth
])
def test_invalid_pits_are_refused_naming_the_field(layout, field):
    with pytest.raises(InputError) as e:
        validate_layout(layout, G)
    assert e.value.field == field


@pytest.mark.parametrize("u", [float("nan"), float("inf"), "4", None, [4.0], True])
def test_a_pit_is_made_of_finite_numbers(u):
    """Refused where the pit is made, whoever makes it; its range on the flank is checked with the pair."""
    with pytest.raises(InputError) as e:
        Pit(u, 10.0, 1.0, 1.0)
    assert e.value.field == "pit.u_mm"


@pytest.mark.parametrize("text, field", [
    ('{"Z1": 19, "teeth": {"25": []}}', "tooth[25]"),
    ('{"Z1": 19, "teeth": {"3": [{"u_mm": 4}]}}', "tooth[3].pit[0]"),
    ('{"teeth": {}}', "Z1"),
    ("{not json", "layout"),
])
def test_bad_json_names_the_field(text, field):
    with pytest.raises(InputError) as e:
        PitLayout.from_json(text)
    assert e.value.field == field


def test_touching_pits_are_allowed_and_tooth_index_checked():
    lay = PitLayout.healthy(19).with_tooth(1, [Pit(4.0, 10, 1, 1), Pit(6.0, 10, 1, 1)])
    assert validate_layout(lay, G) is lay
    with pytest.raises(InputError, match="tooth"):
        lay.with_tooth(19, [])


def test_carry_layout_rebuilds_presets_and_keeps_other_pits():
    from gearviz.geometry import derive
    from gearviz.pitting import Pit, PitLayout, carry_layout, preset_layout
    old, new = derive(), derive(Z1=23, face_width_mm=30.0)
    moved = carry_layout(preset_layout("moderate", old).renamed("mod"), old, new)
    assert moved.teeth == preset_layout("moderate", new).teeth and moved.name == "mod"   # rows follow the new face
    pit = Pit(u_mm=4.5, z_mm=10.0, radius_mm=0.8, depth_mm=0.5)
    own = PitLayout.healthy(19).with_tooth(18, (pit,)).with_tooth(2, (pit,))
    wider = carry_layout(own, old, new)
    assert wider.Z1 == 23 and wider.teeth[2] == (pit,) and wider.teeth[18] == (pit,) and not any(wider.teeth[19:])
    fewer = derive(Z1=17)
    with pytest.raises(InputError, match=r"Z1: condition '.*' has pits on tooth 19, which a pinion of Z1 = 17"):
        carry_layout(own, old, fewer)        # tooth 19 (1-based) would be lost: refused, never cut silently
    narrow = carry_layout(own.with_tooth(18, ()), old, fewer)
    assert narrow.Z1 == 17 and narrow.teeth[2] == (pit,) and sum(len(t) for t in narrow.teeth) == 1
    assert carry_layout(own, old, old) is own
