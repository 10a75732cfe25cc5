"""The elastic catenary (cdpr.catenary) against an independent lumped-mass cable, the straight
elastic cable as the weight goes to 0, and finite differences of its end-point relations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from cdpr import catenary
from cdpr._catenary_kernels import CAT_BELOW_MIN, CAT_OK, CAT_SLACK, solve_unstrained_length


def lumped_cable_forces(lh: float, h: float, L0: float, w: float, EA: float, N: int = 80) -> tuple[float, float]:
    """(H, V) on B of a chain of N springs (unstrained L0/N, stiffness EA N / L0) with the
    weight w L0 / N at each of the N - 1 inner nodes and half of it at each end, from B = (0, 0)
    to A = (lh, h), in static equilibrium: the minimum of its potential energy, found by
    SciPy's trust-region Newton with the exact Hessian (a generic solver)."""
    seg = L0 / N
    k = EA / seg
    m = N - 1

    def unpack(q: np.ndarray) -> np.ndarray:
        P = np.zeros((N + 1, 2))
        P[1:N] = q.reshape(m, 2)
        P[N] = lh, h
        return P

    def energy(q: np.ndarray) -> float:
        P = unpack(q)
        d = np.linalg.norm(np.diff(P, axis=0), axis=1)
        return float(0.5 * k * np.sum((d - seg) ** 2) + w * seg * np.sum(P[1:N, 1]))

    def grad(q: np.ndarray) -> np.ndarray:
        P = unpack(q)
        D = np.diff(P, axis=0)
        d = np.linalg.norm(D, axis=1)
        f = (k * (d - seg) / d)[:, None] * D  # tension vector of each segment, along it
        g = np.zeros((N + 1, 2))
        g[1:] += f
        g[:-1] -= f
        g[1:N, 1] += w * seg
        return g[1:N].reshape(-1)

    def hess(q: np.ndarray) -> np.ndarray:
        P = unpack(q)
        D = np.diff(P, axis=0)
        Hm = np.zeros((2 * (N + 1), 2 * (N + 1)))
        for j in range(N):
            d = np.linalg.norm(D[j])
            u = D[j] / d
            Kj = k * np.outer(u, u) + k * (d - seg) / d * (np.eye(2) - np.outer(u, u))
            a, b = 2 * j, 2 * (j + 1)
            Hm[a:a + 2, a:a + 2] += Kj
            Hm[b:b + 2, b:b + 2] += Kj
            Hm[a:a + 2, b:b + 2] -= Kj
            Hm[b:b + 2, a:a + 2] -= Kj
        return Hm[2:2 * N, 2:2 * N]

    s = np.linspace(0.0, 1.0, N + 1)[1:N]
    chord = np.hypot(lh, h)
    sag = 0.5 * np.sqrt(max(L0 * L0 - chord * chord, 0.0)) * 1.2  # a first shape: a parabola about as long
    q0 = np.column_stack([s * lh, s * h - 4.0 * sag * s * (1.0 - s)]).reshape(-1)
    res = minimize(energy, q0, jac=grad, hess=hess, method="trust-exact", options={"gtol": 1e-10, "maxiter": 5000})
    P = unpack(res.x)
    D = P[1] - P[0]
    d = np.linalg.norm(D)
    F = k * (d - seg) * D / d  # the first spring pulls B toward node 1
    # every node in equilibrium to 1e-6 of the end force (far below the 1 % compared)
    assert np.max(np.abs(grad(res.x))) < 1e-6 * max(np.linalg.norm(F), w * L0), res.message
    return float(F[0]), float(F[1] - 0.5 * w * seg)  # and B carries half a segment's weight


SPANS = [  # (lh, h, L0 / chord, w, EA): taut and stretched to deeply sagging, anchor above and below
    (8.0, 3.0, 0.9995, 1.1, 5.0e5),
    (8.0, 3.0, 1.0, 1.1, 5.0e5),
    (8.0, 3.0, 1.01, 1.1, 5.0e5),
    (8.0, 3.0, 1.1, 1.1, 5.0e4),
    (8.0, 3.0, 1.5, 1.1, 5.0e4),
    (8.0, 3.0, 2.5, 1.1, 5.0e4),
    (10.0, 0.0, 1.2, 2.0, 1.0e4),
    (6.0, -4.0, 1.3, 0.8, 2.0e4),
    (1.0, 5.0, 1.4, 1.5, 3.0e4),
    (5.0, 2.0, 1.05, 30.0, 2.0e3),   # heavy and soft: elastic sag
]


@pytest.mark.parametrize("lh,h,ratio,w,EA", SPANS)
def test_end_forces_match_a_lumped_mass_cable(lh, h, ratio, w, EA):
    L0 = ratio * np.hypot(lh, h)
    sol = catenary.solve(lh, h, L0, w, EA)
    assert sol.status == CAT_OK
    H, V = lumped_cable_forces(lh, h, L0, w, EA)
    T = np.hypot(sol.H, sol.V)
    assert abs(sol.H - H) <= 0.01 * T and abs(sol.V - V) <= 0.01 * T, (sol, H, V)
    assert abs(sol.H - H) <= 0.01 * abs(H) or abs(H) < 1e-3 * T


def test_shape_matches_the_lumped_cable_midpoint():
    lh, h, L0, w, EA = 8.0, 3.0, 11.0, 1.1, 5.0e4
    sol = catenary.solve(lh, h, L0, w, EA)
    pts = catenary.shape(sol.H, sol.V, L0, w, EA, points=3)
    np.testing.assert_allclose(pts[-1, 1:], [lh, h], atol=1e-9)
    # the middle of the cable (s = L0/2) against the chain's middle node
    N = 80
    seg = L0 / N
    # rebuild the chain's equilibrium through its end force: integrate node by node
    Hl, Vl = lumped_cable_forces(lh, h, L0, w, EA, N)
    P = np.zeros(2)
    Fx, Fz = Hl, Vl + 0.5 * w * seg  # the first segment's tension vector (toward A)
    for j in range(N // 2):
        T = np.hypot(Fx, Fz)
        stretch = seg * (1.0 + T / EA)
        P = P + stretch * np.array([Fx, Fz]) / T
        Fz += w * seg
    assert np.linalg.norm(P - pts[1, 1:]) <= 0.01 * np.hypot(lh, h)


@pytest.mark.parametrize("lh,h,ratio", [(8.0, 3.0, 0.999), (8.0, 3.0, 1.0 + 1e-6), (8.0, -3.0, 0.99), (2.0, 6.0, 0.98)])
def test_weightless_limit_is_the_straight_elastic_cable(lh, h, ratio):
    EA = 2.0e5
    L0 = ratio * np.hypot(lh, h)
    straight = catenary.solve(lh, h, L0, 0.0, EA)
    c = np.hypot(lh, h)
    T = EA * max(c - L0, 0.0) / L0  # pull-only
    np.testing.assert_allclose([straight.H, straight.V], [T * lh / c, T * h / c], rtol=1e-14)
    if ratio < 1.0:
        for w in (1e-3, 1e-6, 1e-9):
            light = catenary.solve(lh, h, L0, w, EA)
            assert light.status == CAT_OK
            W = w * L0
            # the difference is of the order of the cable's weight
            assert abs(light.H - straight.H) <= 2 * W + 1e-9 * T and abs(light.V - straight.V) <= 2 * W + 1e-9 * T


def test_weightless_slack_cable_has_no_force():
    sol = catenary.solve(3.0, 4.0, 5.5, 0.0, 1e5)
    assert sol.status == CAT_SLACK and sol.H == 0.0 and sol.V == 0.0


def _random_states(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        L0 = rng.uniform(0.5, 15.0)
        w = rng.choice([0.0, rng.uniform(0.01, 5.0)])
        W = w * L0
        H = rng.uniform(0.05, 3.0) * max(W, 1.0)
        V = rng.uniform(-1.5, 1.5) * max(W, 1.0) - (0.5 * W if rng.random() < 0.5 else 0.0)
        EA = 10 ** rng.uniform(3, 6)
        yield H, V, L0, w, EA


@pytest.mark.parametrize("H,V,L0,w,EA", list(_random_states(4, 40)))
def test_flexibility_matches_finite_differences(H, V, L0, w, EA):
    e = catenary.ends(H, V, L0, w, EA)
    for j, (dH, dV, dL) in enumerate([(1, 0, 0), (0, 1, 0), (0, 0, 1)]):
        step = 1e-6 * (max(abs(H), abs(V), 1.0) if j < 2 else L0)
        plus = catenary.ends(H + step * dH, V + step * dV, L0 + step * dL, w, EA)
        minus = catenary.ends(H - step * dH, V - step * dV, L0 - step * dL, w, EA)
        fd = (np.array([plus.span, plus.rise]) - np.array([minus.span, minus.rise])) / (2 * step)
        exact = e.flexibility[:, j] if j < 2 else e.d_length
        np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=1e-8 * np.abs(exact).max())
    np.testing.assert_allclose(e.flexibility, e.flexibility.T)
    assert np.all(np.linalg.eigvalsh(e.flexibility) > 0)  # positive definite: a stable cable


@pytest.mark.parametrize("H,V,L0,w,EA", list(_random_states(5, 40)))
def test_solve_inverts_the_end_point_relations(H, V, L0, w, EA):
    e = catenary.ends(H, V, L0, w, EA)
    sol = catenary.solve(e.span, e.rise, L0, w, EA)
    assert sol.status == CAT_OK
    np.testing.assert_allclose([sol.H, sol.V], [H, V], rtol=1e-8, atol=1e-9 * max(abs(H), abs(V), w * L0))
    warm = catenary.solve(e.span, e.rise, L0, w, EA, guess=(1.01 * H, V + 0.01 * abs(V)))
    np.testing.assert_allclose([warm.H, warm.V], [sol.H, sol.V], rtol=1e-9, atol=1e-9 * max(abs(H), abs(V), 1.0))
    at = catenary.solve(e.span, e.rise, L0, w, EA, guess=(sol.H, sol.V))  # warm at the answer: no step
    assert at.iterations <= 2 and at.H == pytest.approx(sol.H, rel=1e-9)


@pytest.mark.parametrize("h,L0", [(3.0, 2.999), (3.0, 4.0), (3.0, 9.0), (-3.0, 4.0), (-3.0, 2.99)])
def test_vertical_cable_is_the_limit_of_a_small_span(h, L0):
    w, EA = 1.2, 5.0e4
    vertical = catenary.solve(0.0, h, L0, w, EA)
    near = catenary.solve(1e-7, h, L0, w, EA)
    assert vertical.status == CAT_OK and vertical.H == 0.0 and near.status == CAT_OK
    np.testing.assert_allclose(vertical.V, near.V, rtol=1e-5, atol=1e-6 * w * L0)
    e = catenary.ends(0.0, vertical.V, L0, w, EA)
    assert e.span == 0.0 and e.rise == pytest.approx(h, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("lh,h,t", [(8.0, 3.0, 500.0), (8.0, 3.0, 20.0), (8.0, 3.0, 9.0), (4.0, 6.0, 3.0),
                                    (6.0, -2.0, 50.0)])
def test_unstrained_length_gives_the_tension(lh, h, t):
    w, EA = 1.1, 5.0e5
    L0, H, V = catenary.unstrained_length(lh, h, t, w, EA)
    sol = catenary.solve(lh, h, L0, w, EA)
    assert sol.tension == pytest.approx(t, rel=1e-9)
    np.testing.assert_allclose([sol.H, sol.V], [H, V], rtol=1e-8, atol=1e-8 * t)
    # the taut branch: a slightly longer cable pulls less
    assert catenary.solve(lh, h, L0 * (1 + 1e-6), w, EA).tension < t


def test_tension_below_the_least_is_refused():
    L0, H, V, st, tmin = solve_unstrained_length(8.0, 0.0, 1.0, 1.1, 5e5)
    assert st == CAT_BELOW_MIN and tmin > 1.0
    # the least tension is reached: slightly above it there is an answer
    L1, *_ = catenary.unstrained_length(8.0, 0.0, tmin * 1.001, 1.1, 5e5)
    assert L1 > 8.0
    with pytest.raises(ValueError, match="below the least tension"):
        catenary.unstrained_length(8.0, 0.0, 1.0, 1.1, 5e5)


def test_bad_input_refused():
    with pytest.raises(ValueError, match="L0"):
        catenary.solve(1.0, 1.0, -1.0, 1.0, 1e5)
    with pytest.raises(ValueError, match="EA"):
        catenary.solve(1.0, 1.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="w"):
        catenary.solve(1.0, 1.0, 1.0, float("nan"), 1e5)


def test_nearly_free_anchor_end_converges_by_the_nested_fallback():
    # a cable hanging from B down to an anchor 6 m below that it barely reaches: the anchor end
    # at nearly zero tension, where Newton creeps on the kink of T_A (docs/sag.md)
    lh, h, w, EA = 0.0035818209122517055, -6.009519509130357, 1.4525597831042866e-4, 3662.4842604839628
    L0 = float(np.hypot(lh, h))
    sol = catenary.solve(lh, h, L0, w, EA)
    assert sol.status == CAT_OK and sol.H > 0
    e = catenary.ends(sol.H, sol.V, L0, w, EA)
    assert abs(e.span - lh) <= 1e-12 * L0 and abs(e.rise - h) <= 1e-12 * L0
    assert catenary.solve(lh, h, L0, w, EA).anchor_tension(L0, w) < 0.1 * w * L0  # nearly free at A
    L, Hh, Vv, st, tmin = solve_unstrained_length(lh, h, 1.19e-4, w, EA)
    assert st == CAT_BELOW_MIN and tmin > 1.19e-4
