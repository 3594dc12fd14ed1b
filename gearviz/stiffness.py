"""Time-varying mesh stiffness by the potential energy method (docs/model.md §4, paper Eqs. 1–4, 7–10).

Layers, bottom up:

* :func:`section_losses` – what the pits take from the section at height x: chord ΔL (Eq. 5), area
  ΔA (Eq. 6) and second moment ΔI (Eq. 7, generalised to pits of mixed depth, docs/model.md §3 **Resolved**);
* :func:`tooth_compliance` – bending, shear and axial compliance 1/k_b, 1/k_s, 1/k_a of one tooth
  (Eqs. 2–4 with the resolved ΔI/Rb³ bending term and the root-to-base block) at many contact angles
  α1 at once. The α1 dependence is factored out of the integrands (``{1 + cos α1 g}² = 1 + 2 cos α1 g +
  cos² α1 g²``), so all three integrals become cumulative integrals of α1-free functions of α. They
  are evaluated on segments between consecutive lower limits −α1 and the pit edges (where the integrand
  has a square-root kink, docs/model.md §4.1), each segment by Gauss–Legendre after the map
  ``α = p + (q − p)(1 − cos πτ)/2``, which turns the √ endpoint behaviour into an analytic one;
* :func:`tooth_compliance_quad` – the same quantities by ``scipy.integrate.quad`` straight from the
  printed integrands: the accuracy oracle for tests and the benchmark's naive baseline;
* :func:`pair_stiffness` – Eq. 8 for one pinion tooth (its pits) against a healthy gear tooth, cached
  per (geometry, pit key, contact positions): a tooth's pair curve depends only on its own pits;
* :class:`MeshStiffness` – Eq. 9, k_t over pinion angle θ, vectorised, with each pair's contribution
  and the angles where k_t jumps;
* :func:`reduction_table` – Eq. 10, the per-mesh-period reduction of paper Table 2.

Angle convention (docs/model.md §2): pinion angle 0 is where tooth 0 starts to mesh; tooth j enters one mesh
period 2π/Z1 later than tooth j − 1 and stays in contact for ε·2π/Z1. Contact of a tooth that entered
at θ_j is at line-of-action abscissa s = s_start + Rb1(θ − θ_j).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .geometry import PairGeometry, ToothGeometry
from .pitting import PitLayout, tooth_pit_arrays

__all__ = [
    "PitKey", "section_losses", "tooth_compliance", "tooth_compliance_quad", "hertz_stiffness",
    "pair_stiffness", "MeshStiffness", "mesh_stiffness", "reduction_table", "ReductionTable",
    "mean_healthy_stiffness",
]

PitKey = tuple[tuple[float, float, float], ...]
"""Hashable pits of one tooth: sorted (u, r, δ) in metres (see :func:`gearviz.pitting.tooth_pit_arrays`)."""

_GL_N = 10
_PHI_Q = 2.0**40
_GL_T, _GL_W = np.polynomial.legendre.leggauss(_GL_N)
_TAU = 0.5 * (_GL_T + 1.0)                      # nodes on [0, 1]
_MAP = 0.5 * (1.0 - np.cos(np.pi * _TAU))       # α = p + (q − p)·_MAP
_JAC = 0.5 * _GL_W * 0.5 * np.pi * np.sin(np.pi * _TAU)  # dτ weights × dα/dτ / (q − p)


# ---------------------------------------------------------------------------------------------------
# Section losses (Eqs. 5–7)
# ---------------------------------------------------------------------------------------------------
def section_losses(x: np.ndarray, h: np.ndarray, L: float, pits: PitKey) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chord, area and second-moment losses of the sections at heights ``x`` (docs/model.md §3, Eqs. 5–7).

    Parameters
    ----------
    x, h
        Section heights above the root section and half thicknesses [m], same shape.
    L
        Face width [m].
    pits
        Sorted (u, r, δ) triples [m] of the tooth.

    Returns
    -------
    dL, dA, dI
        ΣΔL (Eq. 5) [m], ΣΔA = ΣΔL·δ (Eq. 6) [m²] and ΔI [m⁴], the loss of the section's second moment
        about its own (shifted) centroid. For one depth this is exactly Eq. 7,
        ``ΔI = ΔL δ³/12 + A ΔA (h − δ/2)²/(A − ΔA)``, ``A = 2hL``; for mixed depths it is the exact
        parallel-axis result for strips ``[h − δ_i, h]`` removed from the loaded face (docs/model.md §3, Resolved).
    """
    x = np.asarray(x, dtype=float)
    h = np.asarray(h, dtype=float)
    if not pits:
        z = np.zeros_like(x)
        return z, z, z
    p = np.asarray(pits, dtype=float)
    u, r, d = p[:, 0], p[:, 1], p[:, 2]
    gap = r**2 - (x[..., None] - u) ** 2
    chord = 2.0 * np.sqrt(np.maximum(gap, 0.0))          # Eq. 5, per pit
    a = chord * d                                         # Eq. 6, per pit
    yc = h[..., None] - 0.5 * d                           # strip centroids from the section centre
    dL = chord.sum(-1)
    dA = a.sum(-1)
    A = 2.0 * h * L
    S = (a * yc).sum(-1)                                  # first moment of the removed strips
    own = (chord * d**3 / 12.0 + a * yc**2).sum(-1)       # removed strips about the original axis
    dI = own + S**2 / (A - dA)                            # + shift of the centroid (Eq. 7 when δ is common)
    return dL, dA, dI


# ---------------------------------------------------------------------------------------------------
# One tooth: bending, shear, axial compliance (Eqs. 2–4)
# ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Compliances:
    """Compliances of one tooth at the contact angles α1 [m/N]: bending, shear, axial (Eqs. 2–4)."""

    bending: np.ndarray
    shear: np.ndarray
    axial: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.bending + self.shear + self.axial


def _root_block(t: ToothGeometry, E: float, nu: float, L: float, a1: np.ndarray) -> Compliances:
    """Closed-form root-to-base rectangle terms of Eqs. 2–4 (half thickness Rb sin α2)."""
    Z, a0, a2, a3 = t.Z, t.alpha0, t.alpha2, t.alpha3
    c1 = np.cos(a1)
    q = (Z - 2.5) / (Z * math.cos(a0))
    bend = ((1 - q * c1 * math.cos(a3)) ** 3 - (1 - c1 * math.cos(a2)) ** 3) / (2 * E * L * c1 * math.sin(a2) ** 3)
    lever = math.cos(a2) - q * math.cos(a3)
    shear = 1.2 * (1 + nu) * c1**2 * lever / (E * L * math.sin(a2))
    axial = np.sin(a1) ** 2 * lever / (2 * E * L * math.sin(a2))
    return Compliances(bend, shear, axial)


def _integrands(t: ToothGeometry, E: float, nu: float, L: float, alpha: np.ndarray, pits: PitKey):
    """α1-free factors of the Eq. 2–4 integrands at the nodes ``alpha``: (w_b, g, w_s, w_a)."""
    a2 = t.alpha2
    H = np.sin(alpha) + (a2 - alpha) * np.cos(alpha)
    lever = (a2 - alpha) * np.cos(alpha)
    Rb = t.Rb
    if pits:
        x = t.x_of_alpha(alpha)
        _, dA, dI = section_losses(x, Rb * H, L, pits)
    else:
        dA = dI = 0.0
    w_b = 3.0 * lever / (E * (2 * L * H**3 - 3 * dI / Rb**3))          # Eq. 2 (resolved ΔI/Rb³)
    g = (a2 - alpha) * np.sin(alpha) - np.cos(alpha)
    w_s = 1.2 * (1 + nu) * lever / (E * (L * H - 0.5 * dA / Rb))         # Eq. 3
    w_a = lever / (E * (2 * L * H - dA / Rb))                            # Eq. 4
    return w_b, g, w_s, w_a


def _pit_edges_alpha(t: ToothGeometry, pits: PitKey) -> np.ndarray:
    if not pits:
        return np.empty(0)
    p = np.asarray(pits)
    edges = np.concatenate([p[:, 0] - p[:, 1], p[:, 0] + p[:, 1]])
    return np.asarray(t.alpha_of_x(edges))


def tooth_compliance(t: ToothGeometry, E: float, nu: float, L: float, alpha1: np.ndarray,
                     pits: PitKey = ()) -> Compliances:
    """Bending, shear and axial compliance of one tooth at contact angles ``alpha1`` (Eqs. 2–4).

    Vectorised over ``alpha1``: one pass of Gauss–Legendre segments covers every lower limit −α1 at
    once (see the module docstring), split at the pit edges.
    """
    a1 = np.atleast_1d(np.asarray(alpha1, dtype=float))
    lower = -a1
    a2 = t.alpha2
    nodes = np.unique(np.concatenate([lower, _pit_edges_alpha(t, pits), [a2]]))
    nodes = nodes[(nodes >= lower.min()) & (nodes <= a2)]
    p, q = nodes[:-1], nodes[1:]
    alpha = p[:, None] + (q - p)[:, None] * _MAP
    wts = (q - p)[:, None] * _JAC
    w_b, g, w_s, w_a = _integrands(t, E, nu, L, alpha, pits)
    seg = np.stack([(w_b * wts).sum(1), (w_b * g * wts).sum(1), (w_b * g * g * wts).sum(1),
                    (w_s * wts).sum(1), (w_a * wts).sum(1)])
    # cumulative from α2 downwards: value at node i = ∫_{node_i}^{α2}
    cum = np.concatenate([np.cumsum(seg[:, ::-1], axis=1)[:, ::-1], np.zeros((5, 1))], axis=1)
    idx = np.searchsorted(nodes, lower)
    B0, B1, B2, S, A = cum[:, idx]
    c = np.cos(a1)
    root = _root_block(t, E, nu, L, a1)
    return Compliances(bending=root.bending + B0 + 2 * c * B1 + c * c * B2,
                       shear=root.shear + c * c * S,
                       axial=root.axial + np.sin(a1) ** 2 * A)


def tooth_compliance_quad(t: ToothGeometry, E: float, nu: float, L: float, alpha1: float,
                          pits: PitKey = (), epsrel: float = 1e-12) -> Compliances:
    """Reference: Eqs. 2–4 integrated by ``scipy.integrate.quad`` from the printed integrands.

    Independent of :func:`tooth_compliance` (no factoring, no mapping); the pit edges are passed as
    ``points`` so QUADPACK splits there. Slow: for tests and benchmarks.
    """
    a1 = float(alpha1)
    a2 = t.alpha2
    Rb = t.Rb
    c1, s1 = math.cos(a1), math.sin(a1)

    def losses(a: float) -> tuple[float, float]:
        H = math.sin(a) + (a2 - a) * math.cos(a)
        if not pits:
            return 0.0, 0.0
        _, dA, dI = section_losses(np.array([t.x_of_alpha(a)]), np.array([Rb * H]), L, pits)
        return float(dA[0]), float(dI[0])

    def fb(a: float) -> float:
        H = math.sin(a) + (a2 - a) * math.cos(a)
        dA, dI = losses(a)
        return 3 * (1 + c1 * ((a2 - a) * math.sin(a) - math.cos(a))) ** 2 * (a2 - a) * math.cos(a) / (
            E * (2 * L * H**3 - 3 * dI / Rb**3))

    def fs(a: float) -> float:
        H = math.sin(a) + (a2 - a) * math.cos(a)
        dA, _ = losses(a)
        return 1.2 * (1 + nu) * (a2 - a) * math.cos(a) * c1**2 / (E * (L * H - 0.5 * dA / Rb))

    def fa(a: float) -> float:
        H = math.sin(a) + (a2 - a) * math.cos(a)
        dA, _ = losses(a)
        return (a2 - a) * math.cos(a) * s1**2 / (E * (2 * L * H - dA / Rb))

    edges = [e for e in _pit_edges_alpha(t, pits) if -a1 < e < a2]
    kw = dict(epsabs=0.0, epsrel=epsrel, limit=400, points=edges or None)
    root = _root_block(t, E, nu, L, np.array([a1]))
    from scipy import integrate  # the reference only: not imported with gearviz

    vals = [integrate.quad(f, -a1, a2, **kw)[0] for f in (fb, fs, fa)]
    return Compliances(bending=root.bending + vals[0], shear=root.shear + vals[1], axial=root.axial + vals[2])


def hertz_stiffness(E: float, nu: float, L: float, dL: np.ndarray | float = 0.0) -> np.ndarray:
    """Hertzian contact stiffness k_h = πE(L − ΣΔL)/(4(1 − ν²)) (Eq. 1), ΔL at the contact line."""
    return np.pi * E * (L - np.asarray(dL, dtype=float)) / (4 * (1 - nu**2))


# ---------------------------------------------------------------------------------------------------
# One pair (Eq. 8), cached per tooth
# ---------------------------------------------------------------------------------------------------
@lru_cache(maxsize=1024)
def _pair_curve(geo: PairGeometry, pits: PitKey, s_bytes: bytes) -> np.ndarray:
    s = np.frombuffer(s_bytes, dtype=float)
    t1 = geo.pinion
    a1p = geo.pinion_alpha1(s)
    cp = tooth_compliance(t1, geo.E, geo.nu, geo.L, a1p, pits).total
    cg = _gear_compliance(geo, s_bytes)
    dL = section_losses(t1.x_of_alpha(-a1p), t1.h(-a1p), geo.L, pits)[0] if pits else 0.0
    k = 1.0 / (1.0 / hertz_stiffness(geo.E, geo.nu, geo.L, dL) + cp + cg)
    k.setflags(write=False)
    return k


@lru_cache(maxsize=256)
def _gear_compliance(geo: PairGeometry, s_bytes: bytes) -> np.ndarray:
    s = np.frombuffer(s_bytes, dtype=float)
    return tooth_compliance(geo.gear, geo.E, geo.nu, geo.L, geo.gear_alpha1(s)).total


def pair_stiffness(geo: PairGeometry, s: np.ndarray, pits: PitKey = ()) -> np.ndarray:
    """Stiffness of one tooth pair at line-of-action abscissae ``s`` (Eq. 8) [N/m].

    ``1/k = 1/k_h + 1/k_b1 + 1/k_s1 + 1/k_a1 + 1/k_b2 + 1/k_s2 + 1/k_a2``; the pinion tooth carries
    ``pits``, the gear tooth is healthy. Cached by (geometry, pits, s): editing one tooth recomputes
    only that tooth's curve.
    """
    s = np.ascontiguousarray(s, dtype=float)
    return _pair_curve(geo, tuple(pits), s.tobytes())


def cache_clear() -> None:
    """Empty the per-tooth caches (for cold-start benchmarks)."""
    _pair_curve.cache_clear()
    _gear_compliance.cache_clear()


# ---------------------------------------------------------------------------------------------------
# Mesh stiffness over pinion angle (Eq. 9)
# ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MeshStiffness:
    """k_t(θ) of a pinion pit layout meshing with a healthy gear (Eq. 9).

    Call it with pinion angles [rad] (any real, periodic in 2π) to get k_t [N/m]. ``jump_angles`` are
    the angles in [0, 2π) where a pair enters or leaves contact (k_t is smooth between them).
    """

    geo: PairGeometry
    keys: tuple[PitKey, ...]

    @property
    def jump_angles(self) -> np.ndarray:
        g = self.geo
        d = g.mesh_angle
        j = np.arange(g.pinion.Z)
        return np.sort(np.concatenate([j * d, np.mod(j * d + g.contact_angle, 2 * np.pi)]))

    def contributions(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per-pair parts of k_t at ``theta``.

        Returns
        -------
        k_new, k_old, tooth_new, tooth_old
            Stiffness of the pair whose pinion tooth entered last (always in contact) and of the pair
            before it (0 in the single-pair part), with the pinion tooth indices (−1 when none).
        """
        g = self.geo
        Z = g.pinion.Z
        d = g.mesh_angle
        th = np.mod(np.asarray(theta, dtype=float), 2 * np.pi)
        j_new = np.minimum(np.floor(th / d).astype(int), Z - 1)
        # quantise the local angle (2^-40 rad ≈ 1e-12) so every tooth of a uniform grid sees bit-identical
        # contact positions: healthy teeth then share one cached curve and results do not depend on the batch
        phi = np.round((th - j_new * d) * _PHI_Q) / _PHI_Q
        j_old = np.mod(j_new - 1, Z)
        in_old = phi + d < g.contact_angle
        k_new = self._eval(j_new, phi)
        k_old = np.zeros_like(phi)
        if np.any(in_old):
            k_old[in_old] = self._eval(j_old[in_old], phi[in_old] + d)
        return k_new, k_old, j_new, np.where(in_old, j_old, -1)

    def _eval(self, teeth: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Pair stiffness of pinion ``teeth`` at local contact angles ``phi``, one call per distinct key."""
        out = np.empty_like(phi)
        s_of = self.geo.s_start + self.geo.pinion.Rb * phi
        key_idx = {}
        for j in np.unique(teeth):
            key_idx.setdefault(self.keys[j], []).append(j)
        for key, js in key_idx.items():
            mask = np.isin(teeth, js)
            s_u, inv = np.unique(s_of[mask], return_inverse=True)
            out[mask] = pair_stiffness(self.geo, s_u, key)[inv]
        return out

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        k_new, k_old, _, _ = self.contributions(theta)
        return k_new + k_old


def mesh_stiffness(geo: PairGeometry, layout: PitLayout | None = None) -> MeshStiffness:
    """The mesh stiffness function of ``layout`` (healthy when ``None``), Eq. 9."""
    Z = geo.pinion.Z
    if layout is None:
        keys: tuple[PitKey, ...] = tuple(() for _ in range(Z))
    else:
        keys = tuple(tooth_pit_arrays(p) for p in layout.teeth)
    return MeshStiffness(geo=geo, keys=keys)


def mean_healthy_stiffness(geo: PairGeometry, n: int = 512) -> float:
    """Mean healthy mesh stiffness k̄ over one mesh period [N/m] (midpoint rule on n points)."""
    th = (np.arange(n) + 0.5) * geo.mesh_angle / n
    return float(mesh_stiffness(geo)(th).mean())


# ---------------------------------------------------------------------------------------------------
# Eq. 10: reduction per mesh period (paper Table 2)
# ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReductionTable:
    """δ [%] per mesh period 1..n and part (Eq. 10); ``double[i]`` is period i + 1."""

    double: tuple[float, ...]
    single: tuple[float, ...]

    def to_dict(self) -> dict[str, list[float]]:
        return {"double": list(self.double), "single": list(self.single)}


@lru_cache(maxsize=64)
def _part_means(ks: MeshStiffness, start_tooth: int, n_periods: int, n_points: int) -> np.ndarray:
    """Mean k_t over the ``n_points`` midpoints of the double- and single-pair part of each mesh period,
    shape (period, 2): every part evaluated in one call (a table of the default pair: 40 → 23 ms; cached, so the
    healthy reference and the unchanged conditions are not evaluated again after a pit edit)."""
    g = ks.geo
    d, dbl = g.mesh_angle, g.double_pair_angle
    f = (np.arange(n_points) + 0.5) / n_points
    t0 = (start_tooth + np.arange(n_periods))[:, None] * d                       # (period, 1)
    a = np.stack([t0, t0 + dbl], axis=1)                                         # (period, part, 1): double, single
    b = np.stack([t0 + dbl, t0 + d], axis=1)
    return ks((a + (b - a) * f).ravel()).reshape(n_periods, 2, n_points).mean(axis=-1)


def reduction_table(damaged: MeshStiffness, perfect: MeshStiffness, start_tooth: int = 0,
                    n_periods: int = 8, n_points: int = 400) -> ReductionTable:
    """Stiffness reduction per mesh period and part, Eq. 10 (paper Table 2).

    Period 1 starts where ``start_tooth`` starts to mesh (the paper's tooth n − 3). For each period and
    part, δ = |mean(k_damaged) − mean(k_perfect)| / mean(k_perfect) · 100 %, both means over the same
    ``n_points`` midpoints of the part (a dense uniform sampling, docs/model.md §4.3).
    """
    kd = _part_means(damaged, start_tooth, n_periods, n_points)
    kp = _part_means(perfect, start_tooth, n_periods, n_points)
    delta = np.abs(kd - kp) / kp * 100.0
    out = {"double": [float(v) for v in delta[:, 0]], "single": [float(v) for v in delta[:, 1]]}
    return ReductionTable(double=tuple(out["double"]), single=tuple(out["single"]))


def sample_revolution(points_per_period: int, geo: PairGeometry) -> np.ndarray:
    """A uniform grid of pinion angles over one revolution, ``points_per_period`` per mesh period."""
    n = points_per_period * geo.pinion.Z
    return np.arange(n) * (2 * np.pi / n)

