"""Dynamic model and solvers (docs/model.md §5, Eqs. 11–18, 21) on synthetic mesh stiffness curves.

The stiffness here is a stand-in for :mod:`gearviz.stiffness`: a rectangular wave with 19 periods per
revolution (1.860e9 N/m double pair for 0.602 of each period, 1.116e9 single pair), optionally with a
smooth variation inside each part and one reduced tooth (the periods it is in mesh scaled down).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearviz.dynamics import (
    STATE_NAMES,
    DynamicsConfig,
    DynamicsParams,
    interpolation_error,
    simulate,
    state_space,
    static_state,
)
from gearviz.errors import InputError

Z1, Z2 = 19, 31
M_MM, ALPHA0 = 3.2e-3, math.radians(20.0)
R1, R2 = M_MM * Z1 / 2, M_MM * Z2 / 2
RB1, RB2 = R1 * math.cos(ALPHA0), R2 * math.cos(ALPHA0)
KBAR = 1.557e9
REF_RTOL = 1e-8       # reference tolerance for the tests (1e-10 is the default; they agree to ~2e-6)


class SyntheticStiffness:
    """Rectangular mesh stiffness over the pinion angle, 2π-periodic, with its jump angles.

    ``smooth``: relative amplitude of a half-sine hump in each double- and single-pair part (k_t stays
    smooth between jumps); ``reduced``: {mesh period index: relative reduction} (a damaged tooth);
    ``pit``: (mesh period, centre, width as fractions of the period, relative depth) of a narrow smooth
    dip, like the fast stiffness changes a pit edge makes.
    """

    def __init__(self, smooth: float = 0.0, reduced: dict[int, float] | None = None, frac: float = 0.602,
                 k_single: float = 1.116e9, k_double: float = 1.860e9,
                 pit: tuple[int, float, float, float] | None = None) -> None:
        self.smooth, self.reduced, self.frac, self.pit = smooth, dict(reduced or {}), frac, pit
        self.k_single, self.k_double = k_single, k_double
        d = 2 * np.pi / Z1
        j = np.arange(Z1)
        self.jump_angles = np.sort(np.concatenate([j * d, j * d + frac * d]))
        self.calls, self.sizes = 0, []

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        self.calls += 1
        self.sizes.append(np.size(theta))
        th = np.mod(np.asarray(theta, dtype=float), 2 * np.pi)
        d = 2 * np.pi / Z1
        j = np.minimum(np.floor(th / d).astype(int), Z1 - 1)
        ph = th / d - j
        double = ph < self.frac
        k = np.where(double, self.k_double, self.k_single)
        if self.smooth:
            local = np.where(double, ph / self.frac, (ph - self.frac) / (1 - self.frac))
            k = k * (1.0 + self.smooth * np.sin(np.pi * local))
        for period, r in self.reduced.items():
            k = np.where(j == period, k * (1.0 - r), k)
        if self.pit is not None:
            period, centre, width, depth = self.pit
            k = np.where(j == period, k * (1.0 - depth * np.exp(-(((ph - centre) / width) ** 2))), k)
        return k


def params(**kw) -> DynamicsParams:
    return DynamicsParams.from_config(DynamicsConfig(**kw), Rb1=RB1, Rb2=RB2, R1=R1, R2=R2, Z1=Z1, Z2=Z2)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """RMS of the difference of the mean-removed records over the RMS of the mean-removed reference."""
    a = a - a.mean()
    b = b - b.mean()
    return rms(a - b) / rms(b)


def amplitude(y: np.ndarray) -> np.ndarray:
    """One-sided amplitude spectrum of the mean-removed record."""
    y = y - y.mean()
    return 2.0 * np.abs(np.fft.rfft(y)) / y.size


# ---------------------------------------------------------------------------------------------------
# fast vs reference
# ---------------------------------------------------------------------------------------------------
REDUCED = dict(n_rev=1, fs=50e3)
SMOOTH = SyntheticStiffness(smooth=0.04)
PITTED = SyntheticStiffness(smooth=0.04, reduced={3: 0.08, 4: 0.03})


@pytest.fixture(scope="module")
def references():
    """Reference records (BDF), computed once: {(case, zeta): result}."""
    out = {}
    for zeta in (0.0, 0.07, 0.15):
        out["smooth", zeta] = simulate(SMOOTH, KBAR, params(zeta=zeta, **REDUCED), method="reference",
                                       rtol=REF_RTOL, ref_k_grid=None)
    out["pitted", 0.07] = simulate(PITTED, KBAR, params(zeta=0.07, **REDUCED), method="reference", rtol=REF_RTOL,
                                   ref_k_grid=None)
    return out


@pytest.mark.parametrize("case, zeta", [("smooth", 0.0), ("smooth", 0.07), ("smooth", 0.15), ("pitted", 0.07)])
def test_fast_matches_reference(references, case, zeta):
    kt = SMOOTH if case == "smooth" else PITTED
    ref = references[case, zeta]
    fast = simulate(kt, KBAR, params(zeta=zeta, **REDUCED))
    assert fast.t.shape == ref.t.shape and np.array_equal(fast.t, ref.t)
    err = rel_diff(fast.y1, ref.y1)
    assert err <= 1e-4, err
    # every state, not only y1
    for i, name in enumerate(STATE_NAMES):
        e = rel_diff(fast.states[:, i], ref.states[:, i])
        assert e <= 1e-3, (name, e)


def test_mean_only_step_is_worse_on_a_smooth_curve(references):
    """The within-step stiffness slope term matters (and the comparison can fail)."""
    ref = references["smooth", 0.07]
    p = params(zeta=0.07, **REDUCED)
    err_linear = rel_diff(simulate(SMOOTH, KBAR, p).y1, ref.y1)
    err_mean = rel_diff(simulate(SMOOTH, KBAR, p, step_model="mean").y1, ref.y1)
    assert err_mean > 5 * err_linear


def test_jumps_must_be_declared_to_be_split(references):
    """Hiding the jump angles (no exact split, the jump smeared into a step mean) breaks the agreement."""
    ref = references["smooth", 0.07]
    hidden = SyntheticStiffness(smooth=0.04)
    hidden.jump_angles = np.empty(0)
    p = params(zeta=0.07, **REDUCED)
    assert rel_diff(simulate(hidden, KBAR, p).y1, ref.y1) > 1e-3


def test_reference_radau_agrees_with_fast():
    """Radau on a shorter revolution (load 8× faster), against the fast solver (itself checked vs BDF)."""
    p = params(zeta=0.07, n_rev=1, fs=50e3, f_load=8 * 18.4)
    radau = simulate(PITTED, KBAR, p, method="reference", solver="Radau", rtol=REF_RTOL, ref_k_grid=None)
    assert radau.solver == "Radau"
    assert rel_diff(simulate(PITTED, KBAR, p).y1, radau.y1) <= 1e-4


def test_reference_mean_is_the_static_deflection(references):
    for res in references.values():
        assert res.y1.mean() == pytest.approx(res.params.static_y1, rel=1e-3)


# ---------------------------------------------------------------------------------------------------
# physics of the steady state
# ---------------------------------------------------------------------------------------------------
def test_mean_y1_is_minus_m1_over_rb1_k1():
    """Averaging the periodic orbit: kp⟨pm − p1⟩ = M1, Rb1⟨F⟩ = M1, k1⟨y1⟩ = −⟨F⟩ (module docstring)."""
    static = -11.9 / (RB1 * 5.0e8)
    assert static == pytest.approx(-8.331e-7, rel=1e-3)
    for kt in (SMOOTH, PITTED, SyntheticStiffness(reduced={5: 0.3})):
        res = simulate(kt, KBAR, params())
        assert res.y1_static == pytest.approx(static, rel=1e-12)
        assert res.y1.mean() == pytest.approx(static, rel=0.01)
        assert res.y1.mean() == pytest.approx(static, rel=1e-4)      # in fact much closer
        assert 1e-10 < res.y1.std() < 1e-7                           # nanometres about the offset (docs/model.md §5.4)
    # a different torque and bearing stiffness move it as the formula says
    res = simulate(SMOOTH, KBAR, params(M1=20.0, k1=2.5e8))
    assert res.y1.mean() == pytest.approx(-20.0 / (RB1 * 2.5e8), rel=1e-3)


def test_static_state_is_an_equilibrium():
    p = params()
    A0, dA, b = state_space(p, KBAR)
    for k in (1.116e9, 1.557e9, 1.860e9):
        x = static_state(p, k)
        resid = (A0 + k * dA) @ x + b
        assert np.abs(resid).max() <= 1e-9 * np.abs(b).max()
        assert x[0] == pytest.approx(-p.M1 / (p.Rb1 * p.k1), rel=1e-12)


def test_mesh_damping_enters_through_dA_dk():
    """dA/dk carries the resolved mesh damping β = 2ζ√(m_e/k̄) on the velocity columns (Eq. 21)."""
    p = params(zeta=0.07)
    A0, dA, b = state_space(p, KBAR)
    beta = 2 * 0.07 * math.sqrt(p.m_e / KBAR)
    np.testing.assert_allclose(dA[:, 5:], beta * dA[:, :5], rtol=1e-15, atol=0)
    assert dA[5, 0] == pytest.approx(-1 / p.m1) and dA[7, 2] == pytest.approx(-p.Rb1**2 / p.I1)
    _, dA0, _ = state_space(params(zeta=0.0), KBAR)
    assert np.all(dA0[:, 5:] == 0)
    # c_t at the mean stiffness is 2ζ√(m_e k̄) ≈ 3.9e3 N·s/m, not the ~1e8 of the printed Eq. 21
    assert beta * KBAR == pytest.approx(2 * 0.07 * math.sqrt(p.m_e * KBAR)) and 3e3 < beta * KBAR < 5e3


def test_nominal_kinematics_and_frequencies():
    p = params()
    assert p.f_shaft == pytest.approx(18.4 * 31 / 19) and p.f_mesh == pytest.approx(18.4 * 31)
    assert p.f_mesh == pytest.approx(19 * p.f_shaft)
    # Rb1 Ω1 = Rb2 Ω2 for the derived geometry: the nominal parts cancel in the mesh deflection
    assert p.Rb1 * p.omega1 == pytest.approx(p.Rb2 * p.omega2, rel=1e-14)


def test_default_inertias_are_solid_discs():
    p = params()
    assert p.I1 == pytest.approx(0.700 * 0.0304**2 / 2) and p.I1 == pytest.approx(3.23e-4, rel=2e-3)
    assert p.I2 == pytest.approx(1.822 * 0.0496**2 / 2) and p.I2 == pytest.approx(2.24e-3, rel=2e-3)
    assert params(I1=5e-4, I2=3e-3).I1 == 5e-4


def test_record_grid_covers_whole_revolutions():
    for fs, n_rev in ((100e3, 4), (50e3, 1), (37e3, 3)):
        p = params(fs=fs, n_rev=n_rev)
        res = simulate(SMOOTH, KBAR, p)
        S = res.samples_per_rev
        assert res.t.size == res.theta.size == res.y1.size == n_rev * S
        assert res.states.shape == (n_rev * S, len(STATE_NAMES)) and res.state_names == STATE_NAMES
        assert abs(res.fs / fs - 1) <= 0.5 / S
        dt = np.diff(res.t)
        np.testing.assert_allclose(dt, 1 / res.fs, rtol=1e-9)
        # the end point n_rev/f_shaft is excluded: one more step closes exactly n_rev revolutions
        assert res.t[-1] + 1 / res.fs == pytest.approx(n_rev / res.f_shaft, rel=1e-12)
        np.testing.assert_allclose(res.theta, p.theta0 + 2 * np.pi * res.f_shaft * res.t, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(res.y1, res.state("y1"))


def test_record_is_periodic_per_revolution():
    """Chaining all revolutions from the monodromy start reproduces the first revolution in each one."""
    p = params(n_rev=4)
    chained = simulate(SMOOTH, KBAR, p, tile=False)
    S = chained.samples_per_rev
    revs = chained.states.reshape(4, S, -1)
    fluct = revs[0] - revs[0].mean(axis=0)
    for r in range(1, 4):
        assert np.abs(revs[r] - revs[0]).max(axis=0).max() <= 1e-9 * np.abs(fluct).max()
    tiled = simulate(SMOOTH, KBAR, p)
    assert rel_diff(chained.y1, tiled.y1) <= 1e-9
    assert chained.info["periodicity_defect"] <= 1e-12


def test_periodic_start_removes_the_transient(references):
    """Started from the static state instead, the reference record shows a transient."""
    p = params(zeta=0.07, **REDUCED)
    ref = references["smooth", 0.07]
    x_static = static_state(p, KBAR)
    assert np.abs(ref.states[0] - x_static).max() > 0      # the periodic start differs from the static one
    # the fast solver's start returns to itself after one revolution
    fast = simulate(SMOOTH, KBAR, p, tile=False)
    assert fast.info["periodicity_defect"] < 1e-12


# ---------------------------------------------------------------------------------------------------
# spectra
# ---------------------------------------------------------------------------------------------------
F_SHAFT = 18.4 * Z2 / Z1
FS_MESH_ALIGNED = 3325 * F_SHAFT       # ≈ 99.8 kHz: 175 samples per mesh period, every period sampled alike


def test_spectrum_has_mesh_lines_only_when_healthy():
    res = simulate(SyntheticStiffness(), KBAR, params(n_rev=4, fs=FS_MESH_ALIGNED))
    assert res.samples_per_rev == 3325
    amp = amplitude(res.y1)
    mesh_bins = [4 * 19 * h for h in range(1, 6)]
    f = np.fft.rfftfreq(res.y1.size, 1 / res.fs)
    assert f[mesh_bins[0]] == pytest.approx(res.f_mesh, rel=1e-12)
    assert all(amp[b] > 1e-3 * amp[mesh_bins[0]] for b in mesh_bins[:3])
    others = np.delete(amp[1:mesh_bins[-1]], np.array(mesh_bins[:-1]) - 1)
    assert others.max() < 1e-8 * amp[mesh_bins[0]]          # every mesh period is the same


def test_reduced_tooth_makes_sidebands_growing_with_depth():
    """One weaker tooth: lines at (19h ± n) f_s, spaced by the shaft frequency, growing with the reduction."""
    fm_bin = 4 * 19
    sideband_bins = [fm_bin - 4, fm_bin + 4, 2 * fm_bin - 4, 2 * fm_bin + 4]
    levels = []
    for depth in (0.0, 0.02, 0.05, 0.10, 0.20):
        res = simulate(SyntheticStiffness(reduced={3: depth}), KBAR, params(n_rev=4, fs=FS_MESH_ALIGNED))
        amp = amplitude(res.y1)
        levels.append(amp[sideband_bins] / amp[fm_bin])
        if depth > 0:
            f = np.fft.rfftfreq(res.y1.size, 1 / res.fs)
            assert f[fm_bin + 4] - f[fm_bin] == pytest.approx(res.f_shaft, rel=1e-12)
            # sidebands at every shaft order (a once-per-revolution modulation), not between orders
            assert amp[fm_bin + 2] < 1e-8 * amp[fm_bin]
            assert amp[fm_bin + 8] > 1e-3 * amp[fm_bin + 4]
    levels = np.array(levels)
    assert np.all(levels[0] < 1e-8)
    assert np.all(np.diff(levels, axis=0) > 0)                # strictly growing with the depth
    assert np.all(levels[-1] > 3e-3)                          # about 1 % of the mesh line at 20 %


# ---------------------------------------------------------------------------------------------------
# numerics
# ---------------------------------------------------------------------------------------------------
def test_chebyshev_interpolation_in_k_is_at_round_off():
    p = params()
    e_E, e_D = interpolation_error(p, KBAR, 1.116e9, 1.860e9, n_nodes=8)
    assert e_E < 1e-10 and e_D < 1e-8
    e_E4, _ = interpolation_error(p, KBAR, 1.116e9, 1.860e9, n_nodes=4)
    assert e_E4 > 1e-9                                        # too few nodes show


def test_node_count_grows_when_needed():
    p = params(fs=6e3, max_harmonic=5)
    res = simulate(SyntheticStiffness(k_single=0.0), KBAR, p, internal_rate=1.0)
    assert res.info["n_nodes"] > 8 and res.info["interp_check_error"] <= 1e-10


def test_internal_steps_keep_low_sampling_rates_accurate():
    p = params(fs=20e3, n_rev=1)
    kt = SyntheticStiffness(smooth=0.04, pit=(3, 0.3, 0.02, 0.1))      # a 35 µs wide dip
    fine = simulate(kt, KBAR, p, internal_rate=400e3)
    default = simulate(kt, KBAR, p)
    coarse = simulate(kt, KBAR, p, internal_rate=1.0)
    assert default.info["internal_steps_per_sample"] == 5 and coarse.info["internal_steps_per_sample"] == 1
    assert rel_diff(default.y1, fine.y1) < 1e-4 < rel_diff(coarse.y1, fine.y1)


def test_piecewise_constant_curve_needs_no_slope_term():
    """Step means are exact for a piecewise-constant k_t: the slope term changes nothing but the sub-step
    that holds a jump placed on the dt/2^12 grid (≤ 1.2 ns off)."""
    kt = SyntheticStiffness(reduced={2: 0.1})
    p = params(n_rev=1)
    a = simulate(kt, KBAR, p).y1
    b = simulate(kt, KBAR, p, step_model="mean").y1
    assert rel_diff(a, b) < 1e-5
    assert rel_diff(simulate(SMOOTH, KBAR, p).y1, simulate(SMOOTH, KBAR, p, step_model="mean").y1) > 1e-4


def test_stiffness_is_evaluated_once_per_call_on_a_bounded_grid():
    kt = SyntheticStiffness()
    simulate(kt, KBAR, params(n_rev=16))
    assert kt.calls == 1 and kt.sizes[0] <= 5e4


def test_params_are_hashable_and_replaceable():
    a, b = params(), params()
    assert a == b and hash(a) == hash(b)
    c = a.replace(zeta=0.1)
    assert c.zeta == 0.1 and c != a and a.zeta == 0.07
    assert {a: 1}[b] == 1


def test_config_snapshot_from_geometry():
    from gearviz.geometry import derive

    geo = derive()
    p = DynamicsConfig(zeta=0.1).snapshot(geo)
    assert p.zeta == 0.1 and p.Rb1 == geo.pinion.Rb and p.Z2 == 31
    assert p.I1 == pytest.approx(0.7 * geo.pinion.R**2 / 2)


# ---------------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("field, value", [
    ("zeta", -0.01), ("zeta", 1.5), ("c1", -1.0), ("cp", -1.0), ("m1", 0.0), ("m2", -1.0), ("k1", 0.0),
    ("kp", -4e7), ("I1", 0.0), ("Im", -1e-3), ("M1", -1.0), ("f_load", 0.0), ("fs", 5000.0),
    ("n_rev", 0), ("n_rev", -2), ("n_rev", 2.5), ("max_harmonic", 0),
])
def test_bad_parameters_raise_input_error(field, value):
    with pytest.raises(InputError) as e1:
        params().replace(**{field: value})
    assert e1.value.field == field
    if field == "fs":
        assert "5704" in e1.value.message                     # 2 · 5 harmonics · 570.4 Hz
    with pytest.raises(InputError) as e2:
        DynamicsConfig(**{field: value}).snapshot(_geo()) if field != "fs" else params(fs=value)
    assert e2.value.field == field


def _geo():
    from gearviz.geometry import derive

    return derive()


def test_sampling_rate_must_cover_the_analysed_harmonics():
    assert params(fs=6000.0).fs == 6000.0
    with pytest.raises(InputError) as e:
        params(fs=12000.0, max_harmonic=12)
    assert e.value.field == "fs"


def test_bad_solver_arguments():
    p = params(n_rev=1)
    for kw, field in ((dict(method="euler"), "method"), (dict(solver="LSODA"), "solver"),
                      (dict(step_model="cubic"), "step_model"), (dict(n_nodes=1), "n_nodes"),
                      (dict(k_grid=10), "k_grid")):
        with pytest.raises(InputError) as e:
            simulate(SMOOTH, KBAR, p, **kw)
        assert e.value.field == field
    with pytest.raises(InputError) as e:
        simulate(SMOOTH, -1.0, p)
    assert e.value.field == "kbar"
    with pytest.raises(InputError) as e:
        simulate(lambda th: np.ones_like(th), KBAR, p)
    assert e.value.field == "kt"
    bad = SyntheticStiffness(k_single=-1e9)
    with pytest.raises(InputError) as e:
        simulate(bad, KBAR, p)
    assert e.value.field == "kt"
    with pytest.raises(InputError) as e:
        DynamicsParams(Rb2=0.05)
    assert e.value.field == "Rb2"
    with pytest.raises(InputError) as e:
        simulate(SMOOTH, KBAR, p, method="reference", x0=np.zeros(3))
    assert e.value.field == "x0"


def test_undamped_system_is_rejected():
    p = params(c1=0.0, c2=0.0, cp=0.0, cg=0.0, zeta=0.0, n_rev=1)
    with pytest.raises(InputError) as e:
        simulate(SMOOTH, KBAR, p)
    assert e.value.field == "zeta"


def test_a_record_too_long_to_allocate_is_refused_naming_the_field():
    from gearviz.dynamics import MAX_RECORD_SAMPLES
    with pytest.raises(InputError) as e:
        params(f_load=0.01, fs=1e7, n_rev=1000)
    assert e.value.field == "f_load" and f"{MAX_RECORD_SAMPLES:.0e}" in str(e.value)


def test_snapshot_fields_come_from_the_schema():
    """One schema: DynamicsParams has exactly DynamicsConfig's parameters (same defaults,
    the inertias resolved for the paper's pair) plus the pair's radii and tooth counts, so the two cannot drift."""
    import dataclasses

    from gearviz.geometry import derive

    names = [f.name for f in dataclasses.fields(DynamicsParams)]
    config = [n for n in DynamicsConfig.param if n != "name"]
    assert names == [*config, "Rb1", "Rb2", "Z1", "Z2"]
    defaults = DynamicsParams()
    snap = DynamicsConfig().snapshot(derive())
    for n in names:
        if n in config and DynamicsConfig.param[n].default is not None:
            assert getattr(defaults, n) == DynamicsConfig.param[n].default, n
        got, want = getattr(defaults, n), getattr(snap, n)
        if isinstance(want, (int, float)) and not isinstance(want, bool):
            assert got == pytest.approx(want, rel=1e-12), n
        else:                                   # strings and flags: equal, not approximately equal
            assert got == want, n
    assert defaults.replace(zeta=0.1).zeta == 0.1 and hash(defaults) == hash(DynamicsParams())


def test_chebyshev_nodes_are_numpys():
    from gearviz.dynamics.kernels import _cheb_nodes

    for n in (2, 8, 12, 48):
        np.testing.assert_allclose(_cheb_nodes(n), np.polynomial.chebyshev.chebpts1(n)[::-1], rtol=0, atol=4e-16)
