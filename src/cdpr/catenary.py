"""The elastic catenary of one cable (Irvine, *Cable Structures*, 1981), in its vertical plane.

The cable runs from the platform's attachment point B to the anchor A: horizontal span
``lh >= 0`` (m), rise ``h`` of A above B (m), unstrained length ``L0`` (m), weight ``w`` (N
per unstrained metre, ``mass_per_length |gravity|``), axial rigidity ``EA`` (N).  ``H >= 0``
and ``V`` (N) are the horizontal (toward A) and vertical (up) components of the force the
cable exerts on the platform at B; the anchor pulls the cable with ``(H, V + w L0)``.  The
equations, signs and limits are in docs/sag.md; the compiled kernels in
:mod:`cdpr._catenary_kernels`.

```python
from cdpr import catenary
sol = catenary.solve(lh=8.0, h=3.0, L0=8.7, w=0.11, EA=5e5)   # sol.H, sol.V, sol.tension ...
catenary.ends(sol.H, sol.V, 8.7, 0.11, 5e5)                    # span, rise, flexibility, d/dL0
catenary.unstrained_length(8.0, 3.0, tension=200.0, w=0.11, EA=5e5)
catenary.shape(sol.H, sol.V, 8.7, 0.11, 5e5)                   # points along the cable
```
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ._catenary_kernels import (
    CAT_BAD_INPUT,
    CAT_BELOW_MIN,
    CAT_NO_CONVERGE,
    CAT_OK,
    CAT_SLACK,
    catenary_ends,
    solve_catenary,
    solve_unstrained_length,
)

__all__ = ["CatenaryEnds", "CatenarySolution", "SOLVE_STATUS", "ends", "solve", "unstrained_length", "shape"]

#: the text of each solve status
SOLVE_STATUS = {
    CAT_OK: "converged",
    CAT_SLACK: "slack (a weightless cable shorter than its unstrained length: no force)",
    CAT_NO_CONVERGE: "Newton did not converge",
    CAT_BELOW_MIN: "the tension asked for is below the least any unstrained length gives",
    CAT_BAD_INPUT: "bad input (L0 and EA must be positive, w >= 0, lh >= 0, all finite)",
}


class CatenaryEnds(NamedTuple):
    """The end-point relations at end forces (H, V): ``span`` lh and ``rise`` h (m),
    ``flexibility`` (2, 2) ``d(lh, h)/d(H, V)`` m/N (symmetric), ``d_length`` (2,)
    ``d(lh, h)/dL0`` at fixed (H, V)."""

    span: float
    rise: float
    flexibility: NDArray[np.float64]
    d_length: NDArray[np.float64]


class CatenarySolution(NamedTuple):
    """End forces of a solved catenary: ``H``, ``V`` (N, on the platform at B), ``status``
    (a key of :data:`SOLVE_STATUS`), ``iterations`` (Newton steps)."""

    H: float
    V: float
    status: int
    iterations: int

    @property
    def success(self) -> bool:
        return self.status in (CAT_OK, CAT_SLACK)

    @property
    def tension(self) -> float:
        """Tension at the attachment point B, ``sqrt(H^2 + V^2)`` N."""
        return float(np.hypot(self.H, self.V))

    def anchor_tension(self, L0: float, w: float) -> float:
        """Tension at the anchor, ``sqrt(H^2 + (V + w L0)^2)`` N."""
        return float(np.hypot(self.H, self.V + w * L0))


def _positive(name: str, value: float, allow_zero: bool = False) -> float:
    x = float(value)
    if not np.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{name}: expected a {'finite number >= 0' if allow_zero else 'positive finite number'}; "
                         f"got {value!r}")
    return x


def ends(H: float, V: float, L0: float, w: float, EA: float) -> CatenaryEnds:
    """The span and rise (m) of a cable of unstrained length L0 (m), weight w (N/m) and
    axial rigidity EA (N) under end forces ``H > 0`` (or 0: vertical), ``V`` (N), with
    their derivatives (:func:`cdpr._catenary_kernels.catenary_ends`)."""
    lh, h, F11, F12, F22, a, b = catenary_ends(_positive("H", H, True), float(V), _positive("L0", L0),
                                               _positive("w", w, True), _positive("EA", EA))
    return CatenaryEnds(float(lh), float(h), np.array([[F11, F12], [F12, F22]]), np.array([a, b]))


def solve(lh: float, h: float, L0: float, w: float, EA: float,
          guess: tuple[float, float] | None = None) -> CatenarySolution:
    """End forces (H, V) of the elastic catenary with span ``lh`` (m, >= 0), rise ``h`` (m),
    unstrained length ``L0``, weight ``w`` (N/m, >= 0), ``EA`` (N); ``guess`` (H, V) a warm
    start.  A failed solve is a solution with that status (and NaN forces), not an exception;
    bad arguments raise ``ValueError``."""
    H0, V0 = (-1.0, 0.0) if guess is None else (float(guess[0]), float(guess[1]))
    H, V, st, it = solve_catenary(_positive("lh", lh, True), float(h), _positive("L0", L0),
                                  _positive("w", w, True), _positive("EA", EA), H0, V0)
    return CatenarySolution(float(H), float(V), int(st), int(it))


def unstrained_length(lh: float, h: float, tension: float, w: float, EA: float) -> tuple[float, float, float]:
    """``(L0, H, V)``: the unstrained length (m) of the taut branch whose cable pulls on the
    platform with ``tension`` (N) at span ``lh`` and rise ``h``, and its end forces.  A
    tension below the least any length gives raises ``ValueError`` saying that least."""
    L0, H, V, st, tmin = solve_unstrained_length(_positive("lh", lh, True), float(h),
                                                 _positive("tension", tension, True), _positive("w", w, True),
                                                 _positive("EA", EA))
    if st == CAT_BELOW_MIN:
        raise ValueError(f"tension {tension:g} N: below the least tension {tmin:.6g} N that any unstrained length "
                         f"gives at span {lh:g} m, rise {h:g} m (the cable's own weight)")
    if st != CAT_OK:
        raise ValueError(f"tension {tension:g} N at span {lh:g} m, rise {h:g} m: {SOLVE_STATUS[int(st)]}")
    return float(L0), float(H), float(V)


def shape(H: float, V: float, L0: float, w: float, EA: float, points: int = 101) -> NDArray[np.float64]:
    """(points, 3) rows ``(s, x, z)``: the unstrained coordinate s from B (m) and the
    position of that point relative to B, horizontal toward A and up (m):

        x(s) = H s / EA + (H / w) (asinh((V + w s)/H) - asinh(V/H))
        z(s) = (V s + w s^2 / 2) / EA + (sqrt(H^2 + (V + w s)^2) - sqrt(H^2 + V^2)) / w

    (each point computed as the end of a cable of length s, so exact at w -> 0 and H -> 0)."""
    s = np.linspace(0.0, _positive("L0", L0), int(points))
    out = np.zeros((s.size, 3))
    out[:, 0] = s
    for k in range(1, s.size):
        lh, h, *_ = catenary_ends(float(H), float(V), float(s[k]), float(w), float(EA))
        out[k, 1:] = lh, h
    return out
