"""Workspace conditions and metrics (definitions: ``docs/workspace.md``).

Conditions (a pose belongs to the workspace when it holds), by the names that results,
files and the command line use:

* :class:`WrenchClosure` ``wrench-closure``: ``A^T`` has rank m and some ``t > 0`` has
  ``A^T t = 0``.
* :class:`WrenchFeasible` ``wrench-feasible``: every wrench of a required set (given by its
  vertices, offsets from the gravity load unless ``gravity=False``) is ``A^T t`` for some t
  within the tension limits.
* :class:`InterferenceFree` ``interference-free``: no two free cable segments (attachment
  point to anchor, or over a pulley to its exit point) come closer than ``min_distance``
  (pairs sharing an anchor or an attachment point are exempt).
* :class:`StiffnessFeasible` ``stiffness-feasible``: some t within the limits meets the
  required wrench with ``lambda_min(W sym(K(t)) W) >= sigma_min``.

Metrics (one float per pose): ``condition-number``, ``capacity-margin``,
``max-min-eigenvalue``, ``lbsc-cost``.

A robot with sagging cables (``robot.has_sag``, docs/sag.md) evaluates ``wrench-closure``
(of the chords: the limit of high tensions, where the cables straighten), ``wrench-feasible``
and ``stiffness-feasible`` (the sag-aware tension methods, pose by pose) and ``lbsc-cost``;
the others assume straight cables and are refused for it.

Every condition and metric takes the robot's pulleys (docs/pulleys.md) through the
compiled robot model: the structure matrix and the stiffness of the free segments, the
exit points for interference.  A pose where a cable has no free segment (an attachment
point inside a pulley's wheel or on its swivel axis) is outside every workspace
(``evaluate.cable_status``, ``evaluate.NO_GEOMETRY``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .._files import short_repr
from .grid import number_array, shown

__all__ = [
    "CONDITION_NAMES", "METRIC_NAMES", "Condition", "WrenchClosure", "WrenchFeasible", "InterferenceFree",
    "StiffnessFeasible", "wrench_box", "parse_condition", "as_condition", "check_metrics", "Spec", "make_spec",
]

CONDITION_NAMES = ("wrench-closure", "wrench-feasible", "interference-free", "stiffness-feasible")
METRIC_NAMES = ("condition-number", "capacity-margin", "max-min-eigenvalue", "lbsc-cost")
#: metric -> the condition whose parameters (wrench set, bound, weights) it takes
METRIC_SOURCE = {"capacity-margin": "wrench-feasible", "max-min-eigenvalue": "stiffness-feasible",
                 "lbsc-cost": "stiffness-feasible"}


def _float_vector(name: str, value: Any, size: int | None = None) -> NDArray[np.float64]:
    a = number_array(name, value)
    if a.ndim != 1 or (size is not None and a.shape[0] != size):
        want = f"{size} numbers" if size is not None else "a list of numbers"
        raise ValueError(f"{name}: expected {want}; got {shown(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite numbers; got {shown(value)}")
    return a


def _weights(name: str, value: Any, m: int) -> NDArray[np.float64]:
    if value is None:
        return np.ones(m)
    w = _float_vector(f"{name}.weights", value, m)
    if np.any(w <= 0):
        raise ValueError(f"{name}.weights: expected {m} positive numbers; got {shown(value)}")
    return w


class Condition:
    """A workspace condition (base class); ``name`` is the name results use."""

    name: str = ""

    def check(self, robot: Any) -> None:
        """``ValueError`` naming the condition and the field where it does not fit ``robot``."""


@dataclass(frozen=True)
class WrenchClosure(Condition):
    """``wrench-closure``: rank-m structure matrix with a strictly positive null vector."""

    name: str = field(default="wrench-closure", init=False)


@dataclass(frozen=True)
class WrenchFeasible(Condition):
    """``wrench-feasible``: every required wrench is reachable within the tension limits.

    ``wrenches`` (k, m) N, N m: the vertices of the required wrench set (a convex set is
    covered when its vertices are); default one zero wrench.  With ``gravity=True`` (the
    default) each vertex is an offset from the wrench that holds the platform against
    gravity at the pose (COM offset included), so the default is the gravity load alone.
    ``weights`` (m,) scale the wrench coordinates for the ``capacity-margin`` metric only
    (the condition itself is unit-free).
    """

    wrenches: Any = None
    gravity: bool = True
    weights: Any = None
    name: str = field(default="wrench-feasible", init=False)

    def vertices(self, m: int) -> NDArray[np.float64]:
        """The vertices (k, m) as an array, checked."""
        if self.wrenches is None:
            return np.zeros((1, m))
        W = number_array("wrench-feasible.wrenches", self.wrenches)
        if W.ndim == 1:
            W = W[None, :]
        if W.ndim != 2 or W.shape[1] != m or W.shape[0] < 1:
            raise ValueError(f"wrench-feasible.wrenches: expected {m} numbers per wrench (a (k, {m}) array, one "
                             f"wrench per row); got {shown(W)} (shape {list(W.shape)})")
        if not np.all(np.isfinite(W)):
            raise ValueError(f"wrench-feasible.wrenches: expected finite numbers; got {shown(W)}")
        return W

    def check(self, robot: Any) -> None:
        self.vertices(robot.dof)
        _weights("wrench-feasible", self.weights, robot.dof)


@dataclass(frozen=True)
class InterferenceFree(Condition):
    """``interference-free``: every two free cable segments (``p + R b_i`` to the anchor
    ``a_i``, or over a swivelling pulley to its exit point ``C_i``, docs/pulleys.md) stay
    more than ``min_distance`` m apart (default 0: they do not touch).  A pair sharing an
    anchor or an attachment point meets there by construction and is exempt.  Does not
    apply to point-mass robots (2T, 3T), whose cables all end at the same point."""

    min_distance: float = 0.0
    name: str = field(default="interference-free", init=False)

    def check(self, robot: Any) -> None:
        d = self.min_distance
        if isinstance(d, (bool, np.bool_)) or not isinstance(d, (int, float, np.floating, np.integer)) \
                or not np.isfinite(d) or d < 0:
            raise ValueError(f"interference-free.min_distance: expected a finite distance >= 0 m; got {shown(d)}")
        if robot.motion.is_point:
            raise ValueError(f"interference-free does not apply to motion pattern {robot.motion.name}: "
                             "every cable ends at the same point of a point-mass platform")


@dataclass(frozen=True)
class StiffnessFeasible(Condition):
    """``stiffness-feasible``: tensions within the limits meet the required wrench with
    ``lambda_min(W sym(K) W) >= sigma_min`` (N/m, or N m/rad for rotations; K the physical
    stiffness).  ``wrench`` (m,) is added to the gravity load (``gravity=True``, default)
    or taken alone; ``weights`` (m,) the W (default none, as in the paper; see
    :func:`cdpr.rotation_weights`).  ``sigma_min`` may be None only when the condition is
    given to supply parameters to ``max-min-eigenvalue``."""

    sigma_min: Any = None
    wrench: Any = None
    gravity: bool = True
    weights: Any = None
    name: str = field(default="stiffness-feasible", init=False)

    def sigma(self) -> float:
        s = self.sigma_min
        if s is None:
            raise ValueError("stiffness-feasible.sigma_min: a stiffness bound is needed (N/m), e.g. "
                             "StiffnessFeasible(sigma_min=50.0) or 'stiffness-feasible:50'")
        if isinstance(s, (bool, np.bool_)):
            raise ValueError(f"stiffness-feasible.sigma_min: expected a number; got {shown(s)}")
        try:
            v = float(s)
        except (TypeError, ValueError):
            raise ValueError(f"stiffness-feasible.sigma_min: expected a number; got {shown(s)}") from None
        if not np.isfinite(v) or v < 0:
            raise ValueError(f"stiffness-feasible.sigma_min: expected a finite bound >= 0; got {shown(s)}")
        return v

    def offset(self, m: int) -> NDArray[np.float64]:
        if self.wrench is None:
            return np.zeros(m)
        return _float_vector("stiffness-feasible.wrench", self.wrench, m)

    def check(self, robot: Any) -> None:
        if self.sigma_min is not None:
            self.sigma()
        self.offset(robot.dof)
        _weights("stiffness-feasible", self.weights, robot.dof)


def wrench_box(lower: Sequence[float] | NDArray[np.float64],
               upper: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """The 2^m vertices (2^m, m) of the box of wrenches ``lower <= w <= upper``."""
    lo = _float_vector("wrench_box.lower", lower)
    hi = _float_vector("wrench_box.upper", upper, lo.shape[0])
    if np.any(lo > hi):
        raise ValueError(f"wrench_box: lower {shown(lower)} exceeds upper {shown(upper)}")
    return np.array(list(itertools.product(*zip(lo, hi))), dtype=np.float64)


#: the command-line form of the conditions (also in ``cdpr workspace --help`` and docs/workspace.md)
CONDITION_SYNTAX = (
    "wrench-closure | wrench-feasible[:KEY=VALUE...] | interference-free[:D] | "
    "stiffness-feasible:SIGMA[:KEY=VALUE...]; keys (separated by ':'): wrench=W1,...,Wm (one required "
    "wrench, N and N m; repeat for several vertices), box=LO1,...,LOm/HI1,...,HIm (a box of wrenches), "
    "gravity=yes|no (offsets from the gravity load, default yes), weights=W1,...,Wm (capacity-margin "
    "weights for wrench-feasible; the W of lambda_min(W sym(K) W) for stiffness-feasible); "
    "stiffness-feasible takes one wrench= at most and no box=")

_KEYS = {"wrench-feasible": ("wrench", "box", "gravity", "weights"),
         "stiffness-feasible": ("wrench", "gravity", "weights")}


def parse_condition(text: str) -> Condition:
    """A condition from its command-line form (:data:`CONDITION_SYNTAX`): ``wrench-closure``,
    ``wrench-feasible[:wrench=...][:box=LO/HI][:gravity=no][:weights=...]``,
    ``interference-free[:d]``, ``stiffness-feasible:sigma[:wrench=...][:gravity=no][:weights=...]``.
    Every malformed form is a one-line ``ValueError`` quoting the text."""
    if not isinstance(text, str):
        raise ValueError(f"condition: expected a name; got {short_repr(text)}")
    name, _, arg = text.strip().partition(":")
    if name not in CONDITION_NAMES:
        raise ValueError(f"unknown condition {short_repr(text)}; known: {', '.join(CONDITION_NAMES)}")
    if name == "wrench-closure":
        if arg:
            raise ValueError(f"condition {short_repr(text)}: {name} takes no argument")
        return WrenchClosure()
    if name == "interference-free":
        return InterferenceFree(_number(text, arg) if arg else 0.0)
    items = arg.split(":") if arg else []
    sigma = None
    if name == "stiffness-feasible":
        if not items or not items[0].strip() or "=" in items[0]:
            raise ValueError(f"condition {short_repr(text)}: give the bound first, e.g. stiffness-feasible:50")
        sigma = _number(text, items.pop(0))
    values = _key_values(text, name, items)
    gravity = values.get("gravity", "yes")
    if gravity not in ("yes", "no"):
        raise ValueError(f"condition {short_repr(text)}: gravity={short_repr(gravity)}: expected yes or no")
    weights = None if "weights" not in values else _numbers(text, "weights", values["weights"])
    wrenches = [_numbers(text, "wrench", w) for w in values.get("wrench", [])]
    if name == "stiffness-feasible":
        if len(wrenches) > 1:
            raise ValueError(f"condition {short_repr(text)}: stiffness-feasible takes one wrench= at most")
        return StiffnessFeasible(sigma_min=sigma, wrench=wrenches[0] if wrenches else None,
                                 gravity=gravity == "yes", weights=weights)
    if "box" in values:
        lo_text, slash, hi_text = values["box"].partition("/")
        if not slash:
            raise ValueError(f"condition {short_repr(text)}: box={short_repr(values['box'])}: expected "
                             "LO1,...,LOm/HI1,...,HIm (lower and upper corners split by '/')")
        lo, hi = _numbers(text, "box", lo_text), _numbers(text, "box", hi_text)
        if lo.shape != hi.shape or np.any(lo > hi):
            raise ValueError(f"condition {short_repr(text)}: box={short_repr(values['box'])}: expected "
                             "two corners of the same size with lower <= upper")
        wrenches += list(wrench_box(lo, hi))
    if len({w.shape[0] for w in wrenches}) > 1:
        raise ValueError(f"condition {short_repr(text)}: the wrenches have different sizes "
                         f"({', '.join(str(w.shape[0]) for w in wrenches)} numbers)")
    return WrenchFeasible(wrenches=np.array(wrenches) if wrenches else None, gravity=gravity == "yes",
                          weights=weights)


def _key_values(text: str, name: str, items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` items as a dict (``wrench`` as a list: it may repeat; other keys may not)."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not eq or not value:
            raise ValueError(f"condition {short_repr(text)}: {short_repr(item)}: expected KEY=VALUE "
                             f"({', '.join(_KEYS[name])})")
        if key not in _KEYS[name]:
            raise ValueError(f"condition {short_repr(text)}: unknown key {short_repr(key)} for {name}; "
                             f"known: {', '.join(_KEYS[name])}")
        if key == "wrench":
            out.setdefault("wrench", []).append(value)
        elif key in out:
            raise ValueError(f"condition {short_repr(text)}: {key}= given twice")
        else:
            out[key] = value
    return out


def _numbers(text: str, key: str, value: str) -> NDArray[np.float64]:
    parts = [p.strip() for p in value.split(",")]
    try:
        v = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        raise ValueError(f"condition {short_repr(text)}: {key}={short_repr(value)}: expected "
                         "comma-separated numbers") from None
    if not np.all(np.isfinite(v)):
        raise ValueError(f"condition {short_repr(text)}: {key}={short_repr(value)}: expected finite numbers")
    return v


def _number(text: str, arg: str) -> float:
    try:
        v = float(arg)
    except ValueError:
        raise ValueError(f"condition {short_repr(text)}: {short_repr(arg)} is not a number") from None
    if not np.isfinite(v):
        raise ValueError(f"condition {short_repr(text)}: {short_repr(arg)} is not a finite number")
    return v


def as_condition(c: Any) -> Condition:
    """A :class:`Condition` from a condition or its name (or command-line form)."""
    if isinstance(c, Condition):
        return c
    if isinstance(c, str):
        return parse_condition(c)
    raise ValueError(f"condition: expected a Condition or a name; got {shown(c)}")


def check_metrics(metrics: Any) -> tuple[str, ...]:
    """The metric names, checked (unknown or repeated names: ``ValueError`` naming them)."""
    if metrics is None:
        return ()
    if isinstance(metrics, str):
        metrics = [metrics]
    out: list[str] = []
    for name in metrics:
        if name not in METRIC_NAMES:
            raise ValueError(f"unknown metric {short_repr(name)}; known: {', '.join(METRIC_NAMES)}")
        if name in out:
            raise ValueError(f"metric {name!r} given twice")
        out.append(name)
    return tuple(out)


@dataclass(frozen=True)
class Spec:
    """Everything a chunk needs, resolved and checked (picklable, small)."""

    conditions: tuple[str, ...]
    metrics: tuple[str, ...]
    feasible_wrenches: NDArray[np.float64]
    feasible_gravity: bool
    feasible_box: bool
    box_centre: NDArray[np.float64]
    box_half: NDArray[np.float64]
    margin_weights: NDArray[np.float64]
    min_distance: float
    sigma: float
    stiffness_offset: NDArray[np.float64]
    stiffness_gravity: bool
    stiffness_weights: NDArray[np.float64]
    combos: NDArray[np.int64]
    combos_r: NDArray[np.int64]
    closure_vertex: bool
    exempt: NDArray[np.bool_]
    #: closure / feasibility by one HiGHS LP per pose (the exact enumerations exceed MAX_COMBINATIONS)
    closure_lp: bool = False
    feasible_lp: bool = False
    #: how each condition is decided, by name (recorded in the result's parameters)
    methods: tuple[tuple[str, str], ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return self.conditions + self.metrics

    def parameters(self) -> dict[str, Any]:
        """The resolved parameters as plain JSON-able values (for result files)."""
        out: dict[str, Any] = {}
        methods = dict(self.methods)
        if "wrench-closure" in methods:
            out["wrench-closure"] = {"method": methods["wrench-closure"]}
        if "wrench-feasible" in self.conditions or "capacity-margin" in self.metrics:
            out["wrench-feasible"] = {"wrenches": self.feasible_wrenches.tolist(), "gravity": self.feasible_gravity,
                                      "weights": self.margin_weights.tolist()}
            if "wrench-feasible" in methods:
                out["wrench-feasible"]["method"] = methods["wrench-feasible"]
        if "interference-free" in self.conditions:
            out["interference-free"] = {"min_distance": self.min_distance}
        if "stiffness-feasible" in self.conditions or {"max-min-eigenvalue", "lbsc-cost"} & set(self.metrics):
            out["stiffness-feasible"] = {"sigma_min": None if np.isnan(self.sigma) else self.sigma,
                                         "wrench": self.stiffness_offset.tolist(), "gravity": self.stiffness_gravity,
                                         "weights": self.stiffness_weights.tolist()}
            if "stiffness-feasible" in methods:
                out["stiffness-feasible"]["method"] = methods["stiffness-feasible"]
        return out


#: most column choices C(n, k) an exact enumeration takes (facet normals: k = m - 1; null-space
#: vertices: k = n - m); beyond, wrench closure and wrench feasibility are decided by one HiGHS
#: LP per pose and the capacity-margin metric is refused
MAX_COMBINATIONS = 2_000_000


def _fits(n: int, k: int) -> bool:
    """The C(n, k) subsets are few enough to enumerate (at most :data:`MAX_COMBINATIONS`)."""
    return k >= 0 and math.comb(n, k) <= MAX_COMBINATIONS


def _combinations(n: int, k: int) -> NDArray[np.int64]:
    """The C(n, k) k-subsets of the cables (C, k), lexicographic."""
    count = math.comb(n, k)
    if count > MAX_COMBINATIONS:
        raise ValueError(f"robot: {n} cables give {count} subsets of {k} to enumerate, more than "
                         f"the {MAX_COMBINATIONS} (MAX_COMBINATIONS) the exact methods take")
    return np.array(list(itertools.combinations(range(n), k)), dtype=np.int64).reshape(count, k)


def _exempt_pairs(robot: Any) -> NDArray[np.bool_]:
    A = np.asarray(robot.anchors, dtype=float)
    B = np.asarray(robot.attachments, dtype=float)
    scale = max(1.0, float(np.abs(A).max()))
    same_a = np.linalg.norm(A[:, None] - A[None], axis=-1) <= 1e-12 * scale
    same_b = np.linalg.norm(B[:, None] - B[None], axis=-1) <= 1e-12 * scale
    return np.ascontiguousarray(same_a | same_b)


def _as_box(V: NDArray[np.float64]) -> tuple[bool, NDArray[np.float64], NDArray[np.float64]]:
    """(is a box, centre, half widths): the vertices V (k, m) span an axis-aligned box when
    every corner of their bounding box is one of them (then ``conv V`` is that box)."""
    lo, hi = V.min(axis=0), V.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    rows = {tuple(v) for v in V.tolist()}
    spans = [sorted({a, b}) for a, b in zip(lo.tolist(), hi.tolist())]
    if math.prod(len(s) for s in spans) > 4096:
        return False, centre, half
    corners = itertools.product(*spans)
    return all(tuple(c) in rows for c in corners), np.ascontiguousarray(centre), np.ascontiguousarray(half)


#: how the conditions are decided on a robot with sagging cables (docs/sag.md, "Workspace with sag")
SAG_FEASIBLE = ("sag: each required-wrench vertex by the sag-aware lp (sequential linearisation of the exact "
                "catenary wrench, one pose at a time); the vertices only: with sag the reachable wrench set is "
                "not a polytope, so the vertices do not certify their hull")
SAG_STIFFNESS = "sag: the sag-aware lbsc (sequential linearisation, local), one pose at a time"
#: what a robot with sagging cables evaluates (the others assume straight cables)
SAG_CONDITIONS = ("wrench-closure", "wrench-feasible", "stiffness-feasible")
SAG_METRICS = ("lbsc-cost",)


def _check_sag(robot: Any, names: list[str], mets: tuple[str, ...]) -> None:
    """Refuse, saying why, the conditions and metrics that assume straight cables on a
    robot with sagging cables."""
    for n in names:
        if n not in SAG_CONDITIONS:
            raise ValueError(f"condition {n!r} is not available for a robot with sagging cables (its cables are "
                             f"catenaries, not the straight segments it checks); available: "
                             f"{', '.join(SAG_CONDITIONS)}")
    for n in mets:
        if n not in SAG_METRICS:
            raise ValueError(f"metric {n!r} is not available for a robot with sagging cables (it is defined on the "
                             f"straight cables' structure matrix and stiffness pencil); available: "
                             f"{', '.join(SAG_METRICS)}")


def make_spec(robot: Any, conditions: Any, metrics: Any) -> Spec:
    """Resolve and check conditions (objects or names) and metric names against ``robot``.

    A metric takes its parameters from the matching condition of the same call
    (``capacity-margin`` from ``wrench-feasible``, the stiffness metrics from
    ``stiffness-feasible``), else the defaults; ``lbsc-cost`` needs a bound, so without a
    ``stiffness-feasible`` condition it is refused.
    """
    if conditions is None:
        conditions = []
    if isinstance(conditions, (str, Condition)):
        conditions = [conditions]
    conds = [as_condition(c) for c in conditions]
    names = [c.name for c in conds]
    for n in names:
        if names.count(n) > 1:
            raise ValueError(f"condition {n!r} given twice")
    mets = check_metrics(metrics)
    if not conds and not mets:
        raise ValueError("conditions, metrics: nothing to evaluate; give at least one condition or metric")
    for c in conds:
        c.check(robot)
    if getattr(robot, "has_sag", False):
        _check_sag(robot, names, mets)
    by = {c.name: c for c in conds}
    m = robot.dof
    wf = by.get("wrench-feasible", WrenchFeasible())
    assert isinstance(wf, WrenchFeasible)
    sf = by.get("stiffness-feasible", StiffnessFeasible())
    assert isinstance(sf, StiffnessFeasible)
    if "stiffness-feasible" in by:
        sf.sigma()  # the condition needs its bound
    if "lbsc-cost" in mets and sf.sigma_min is None:
        raise ValueError("metric 'lbsc-cost' needs a stiffness bound: add a stiffness-feasible condition "
                         "(e.g. 'stiffness-feasible:50')")
    inter = by.get("interference-free")
    V = np.ascontiguousarray(wf.vertices(m))
    n, r = robot.n_cables, robot.n_cables - m
    facets_fit, vertices_fit = _fits(n, m - 1), r >= 1 and _fits(n, r)
    if "capacity-margin" in mets and not facets_fit:
        raise ValueError(f"metric 'capacity-margin': {n} cables on {m} degrees of freedom give "
                         f"C({n}, {m - 1}) = {math.comb(n, m - 1)} facet normals to enumerate, more than "
                         f"MAX_COMBINATIONS = {MAX_COMBINATIONS}; this metric has no solver fallback (the "
                         "conditions wrench-closure and wrench-feasible do: ask for them without it)")
    facets = f"C({n}, {m - 1}) = {math.comb(n, m - 1)} facet normals"
    vertices = f" and C({n}, {r}) = {math.comb(n, r)} null-space vertex choices" if r >= 1 else ""
    beyond = "solver fallback: one HiGHS LP per pose{} ({} exceed MAX_COMBINATIONS = " + f"{MAX_COMBINATIONS})"
    methods: list[tuple[str, str]] = []
    # closure: the cheaper exact test (null-space vertices C(n, r) r^3, facet normals C(n, m-1) m^3)
    # among those within the limit, else the LP
    want_closure = "wrench-closure" in names
    vertex = want_closure and vertices_fit and (
        not facets_fit or math.comb(n, r) * r ** 3 <= math.comb(n, m - 1) * m ** 3)
    closure_lp = want_closure and not vertex and not facets_fit
    sag = bool(getattr(robot, "has_sag", False))
    if want_closure:
        methods.append(("wrench-closure", "exact: null-space vertices" if vertex else
                        beyond.format("", facets + vertices) if closure_lp else "exact: facet normals"))
    feasible_lp = "wrench-feasible" in names and not facets_fit
    if "wrench-feasible" in names:
        methods.append(("wrench-feasible", SAG_FEASIBLE if sag else beyond.format(" and required-wrench vertex", facets)
                        if feasible_lp else "exact: facet normals"))
    if sag and "stiffness-feasible" in names:
        methods.append(("stiffness-feasible", SAG_STIFFNESS))
    need_facets = (want_closure and not vertex and not closure_lp) or \
        ("wrench-feasible" in names and not feasible_lp) or "capacity-margin" in mets
    combos = _combinations(n, m - 1) if need_facets else np.zeros((0, m - 1), dtype=np.int64)
    combos_r = _combinations(n, r) if vertex else np.zeros((0, max(r, 0)), dtype=np.int64)
    is_box, centre, half = _as_box(V)
    return Spec(
        conditions=tuple(names), metrics=mets,
        feasible_wrenches=V, feasible_gravity=bool(wf.gravity), feasible_box=is_box, box_centre=centre,
        box_half=half,
        margin_weights=_weights("wrench-feasible", wf.weights, m),
        min_distance=float(inter.min_distance) if isinstance(inter, InterferenceFree) else 0.0,
        sigma=sf.sigma() if sf.sigma_min is not None else np.nan,
        stiffness_offset=np.ascontiguousarray(sf.offset(m)), stiffness_gravity=bool(sf.gravity),
        stiffness_weights=_weights("stiffness-feasible", sf.weights, m),
        combos=combos, combos_r=combos_r, closure_vertex=vertex,
        exempt=_exempt_pairs(robot), closure_lp=closure_lp, feasible_lp=feasible_lp, methods=tuple(methods),
    )
