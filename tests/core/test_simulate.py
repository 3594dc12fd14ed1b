"""End-to-end physics of `gearviz.simulate` with the real potential-energy stiffness (docs/model.md §5–§6)."""

import numpy as np
import pytest

import gearviz
from gearviz.signals import order_spectrum

# reduced case: one revolution (the reference solver costs ~15 s per revolution whatever the rate); the fast
# solver averages k_t over each sample, so the comparison needs the real 100 kHz rate
REDUCED = {"n_rev": 1, "fs": 100e3}


def _rms(x):
    return float(np.sqrt(np.mean(x**2)))


@pytest.mark.parametrize("level, zeta", [("moderate", 0.07), ("severe", 0.0), ("severe", 0.15)])
def test_fast_matches_reference_solver(level, zeta):
    fast = gearviz.simulate(layout=level, zeta=zeta, dynamics=REDUCED, method="fast")
    ref = gearviz.simulate(layout=level, zeta=zeta, dynamics=REDUCED, method="reference")
    a = fast.y1 - fast.y1.mean()
    b = ref.y1 - ref.y1.mean()
    assert _rms(a - b) <= 1e-4 * _rms(b)


@pytest.fixture(scope="module")
def sims():
    return {lvl: gearviz.simulate(layout=lvl) for lvl in ("perfect", "slight", "moderate", "severe")}


def test_mean_y1_is_the_static_deflection(sims):
    for s in sims.values():
        static = -11.9 / (s.geometry.pinion.Rb * 5.0e8)
        assert s.y1.mean() == pytest.approx(static, rel=0.01)


def _orders(s):
    return order_spectrum(s.raw, s.record.n_rev)


def test_spectrum_has_mesh_harmonics(sims):
    q, a = _orders(sims["perfect"])
    for h in (1, 2, 3):
        line = a[np.argmin(np.abs(q - 19 * h))]
        near = a[(np.abs(q - 19 * h) > 0.5) & (np.abs(q - 19 * h) < 9)]
        assert line > 20 * near.max()


def _sideband_energy(s):
    q, a = _orders(s)
    side = np.zeros_like(q, dtype=bool)
    for h in range(1, 6):
        for k in (1, 2, 3):
            side |= np.isclose(q, 19 * h + k) | np.isclose(q, 19 * h - k)
    return float(np.sqrt(np.sum(a[side] ** 2)))


def test_sidebands_spaced_by_shaft_order_grow_with_severity(sims):
    e = {lvl: _sideband_energy(s) for lvl, s in sims.items()}
    assert e["perfect"] < 1e-3 * e["severe"]       # healthy: periodic per mesh, no shaft-order sidebands
    assert e["slight"] < e["moderate"] < e["severe"]
    # slight barely differs from perfect; moderate and severe clearly do
    d = {lvl: _rms(sims[lvl].raw - sims["perfect"].raw) / _rms(sims["perfect"].raw) for lvl in sims}
    assert d["slight"] < 0.25 * d["moderate"] and d["moderate"] < d["severe"]


def test_fsb_holds_only_first_order_sidebands(sims):
    q, a = order_spectrum(sims["severe"].fsb, sims["severe"].record.n_rev)
    allowed = np.zeros_like(q, dtype=bool)
    for h in range(1, int(q.max() // 19) + 1):
        allowed |= np.isclose(q, 19 * h - 1) | np.isclose(q, 19 * h + 1)
    assert a[~allowed].max() < 1e-9 * a[allowed].max()
    s = sims["severe"]
    np.testing.assert_allclose(s.res, s.diff + s.fsb, rtol=0, atol=1e-12 * np.abs(s.res).max())


def test_noise_matches_snr_and_is_seeded():
    a = gearviz.simulate(layout="moderate", snr_db=0.0, seed=5)
    b = gearviz.simulate(layout="moderate", snr_db=0.0, seed=5)
    c = gearviz.simulate(layout="moderate", snr_db=0.0, seed=6)
    np.testing.assert_array_equal(a.raw, b.raw)
    assert not np.array_equal(a.raw, c.raw)
    clean = gearviz.simulate(layout="moderate")
    noise = a.signals.y_time - clean.signals.y_time
    assert np.var(noise) == pytest.approx(np.var(clean.signals.y_time), rel=0.05)
