"""Figures of a workspace result: maps of masks, heat maps of metrics, slices and a 3D view.

Planar robots: one panel per condition (where it holds) and per metric (heat map), with
the anchors, the frame (the anchors' bounding box) and, where asked, a trajectory drawn on
it.  A heat map's colour scale spans the 1st to 99th percentile of its finite values (the
condition number: its smallest value to the 95th percentile); the colour bar's label says so
and its arrows show that values beyond were clipped to the end colours.  Spatial robots:
per name, slices at chosen heights (default: the lowest, middle and highest grid levels)
and, for conditions, a 3D view of the positions where they hold.

A grid is drawn from a subsample (every k-th point per axis, at most :data:`MAX_PIXELS` per
axis of a map, :data:`MAX_3D_PER_AXIS` per axis of a 3D view): only the values drawn are
read, so the figure of a streamed Zarr result of any size needs little memory (the title
says when it is subsampled).  A panel where nothing holds, or no value is defined, says so
("no poses satisfy ...") instead of showing a colour bar of nothing.

This module knows a result only by the attributes it reads (:class:`ResultLike`), so it
does not import :mod:`.result` (which imports this one to draw ``res.plot()``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, Sequence

import numpy as np

from .grid import Grid

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["plot_workspace", "MAX_PIXELS", "MAX_3D_PER_AXIS", "ResultLike"]

#: most grid points drawn along an axis of a map (a finer grid is subsampled)
MAX_PIXELS = 500
#: most grid points drawn along an axis of a 3D view
MAX_3D_PER_AXIS = 40


class ResultLike(Protocol):
    """What a figure reads of a :class:`~cdpr.workspace.WorkspaceResult`."""

    robot: Any
    grid: Grid | None
    masks: dict
    metrics: dict
    parameters: dict

    @property
    def names(self) -> list[str]: ...

    @property
    def positions(self) -> np.ndarray: ...

_UNITS = {"condition-number": "", "capacity-margin": "N, N m", "max-min-eigenvalue": "N/m, N m/rad",
          "lbsc-cost": "N (sum of tensions)"}


def _names(res: ResultLike, names: Any) -> list[str]:
    if names is None:
        return res.names
    if isinstance(names, str):
        names = [names]
    out = list(names)
    for n in out:
        if n not in res.masks and n not in res.metrics:
            raise ValueError(f"names: no {n!r} in this result (it has: {', '.join(res.names)})")
    return out


def _values(res: ResultLike, name: str) -> np.ndarray:
    """All values of ``name`` (plain poses only: they are in memory already)."""
    v = res.masks[name] if name in res.masks else res.metrics[name]
    return np.asarray(v[:])


def _stride(n: int, most: int) -> int:
    return max(1, -(-n // most))


def _sample(res: ResultLike, name: str, index: Sequence[np.ndarray]) -> np.ndarray:
    """The values of ``name`` at the grid points ``index`` (one index array per axis; their
    product, C order), reading only those (a stored array: the chunks that hold them)."""
    assert res.grid is not None
    v = res.masks[name] if name in res.masks else res.metrics[name]
    flat = np.ravel_multi_index(np.ix_(*index), res.grid.shape).reshape(-1)
    if hasattr(v, "get_coordinate_selection"):
        out = v.get_coordinate_selection(flat)
    else:
        out = np.asarray(v)[flat]
    return np.asarray(out).reshape([len(i) for i in index])


def _nothing(res: ResultLike, name: str) -> str:
    """Why a panel of ``name`` has nothing to show."""
    if name in res.masks:
        return f"no poses satisfy {name} here"
    if name == "lbsc-cost":
        sigma = (res.parameters.get("stiffness-feasible") or {}).get("sigma_min")
        bound = f" (sigma_min = {sigma:g} N/m)" if isinstance(sigma, (int, float)) else ""
        return f"no poses satisfy\nstiffness-feasible{bound}\nhere: no LBSC cost defined"
    if name == "max-min-eigenvalue":
        return "no poses satisfy the required wrench\nwithin the tension limits here"
    return f"no pose has a finite\n{name} here"


def _say(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.15",
            bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "0.6", "alpha": 0.9}, zorder=5)


def _draw_frame(ax: Any, robot: Any, dims: tuple[int, int] = (0, 1)) -> None:
    A = np.asarray(robot.anchors)[:, list(dims)]
    lo, hi = A.min(axis=0), A.max(axis=0)
    ax.plot([lo[0], hi[0], hi[0], lo[0], lo[0]], [lo[1], lo[1], hi[1], hi[1], lo[1]], color="0.3", lw=0.8, ls="--")
    ax.plot(A[:, 0], A[:, 1], "k^", ms=7, label="anchors", clip_on=False)
    xl, yl = ax.get_xlim(), ax.get_ylim()
    pad = 0.04 * max(hi[0] - lo[0], hi[1] - lo[1], 1e-9)
    ax.set_xlim(min(xl[0], lo[0] - pad), max(xl[1], hi[0] + pad))
    ax.set_ylim(min(yl[0], lo[1] - pad), max(yl[1], hi[1] + pad))


def _draw_trajectory(ax: Any, trajectory: Any, dims: tuple[int, int] = (0, 1)) -> None:
    if trajectory is None:
        return
    T = np.asarray(trajectory, dtype=float)
    ax.plot(T[:, dims[0]], T[:, dims[1]], color="crimson", lw=2.2, label="trajectory")


def _colour_range(name: str, finite: np.ndarray) -> tuple[float, float, str]:
    """The colour scale (vmin, vmax) of a heat map of the finite values ``finite`` and how it
    is chosen: the 1st to 99th percentile (a few extreme poses near a boundary do not wash
    out the map), for ``condition-number`` (unbounded near singular poses) the smallest
    value to the 95th percentile.  Values beyond are drawn in the end colours."""
    if name == "condition-number":
        return float(finite.min()), float(np.percentile(finite, 95)), "min\u201395th percentile"
    return float(np.percentile(finite, 1)), float(np.percentile(finite, 99)), "1st\u201399th percentile"


def _panel(fig: Any, ax: Any, res: ResultLike, name: str, img: np.ndarray, extent: list[float],
           what: str) -> None:
    from matplotlib.colors import ListedColormap

    if name in res.masks:
        two = ListedColormap(["#d9d9d9", "#2a9d8f"])
        ax.imshow(img.astype(float), origin="lower", extent=extent, cmap=two, vmin=0, vmax=1,
                  interpolation="nearest", aspect="equal")
        frac = float(np.mean(img)) if img.size else 0.0
        ax.set_title(f"{name} {what}\n(holds at {100 * frac:.1f}% of the slice)", fontsize=9)
        if not np.any(img):
            _say(ax, _nothing(res, name))
    else:
        import matplotlib

        data = np.where(np.isfinite(img), img, np.nan)
        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="#d9d9d9")
        fin = data[np.isfinite(data)]
        if not fin.size:  # nothing defined: no colour bar of nothing, say why
            ax.imshow(np.zeros(data.shape), origin="lower", extent=extent, cmap=ListedColormap(["#d9d9d9"]),
                      interpolation="nearest", aspect="equal")
            ax.set_title(f"{name} {what}\n(grey: not defined)", fontsize=9)
            _say(ax, _nothing(res, name))
            return
        vmin, vmax, scale = _colour_range(name, fin)
        im = ax.imshow(data, origin="lower", extent=extent, cmap=cmap, vmin=vmin, vmax=vmax,
                       interpolation="nearest", aspect="equal")
        low, high = bool(fin.min() < vmin), bool(fin.max() > vmax)  # clipped values: arrows on the bar
        cb = fig.colorbar(im, ax=ax, shrink=0.85,
                          extend="both" if low and high else "min" if low else "max" if high else "neither")
        unit = _UNITS.get(name, "")
        cb.set_label(f"{unit}\n(colour scale: {scale})" if unit else f"colour scale: {scale}", fontsize=8)
        ax.set_title(f"{name} {what}\n(grey: not defined)", fontsize=9)


def plot_workspace(res: ResultLike, names: Any = None, *, trajectory: Any = None,
                   heights: Sequence[float] | None = None, title: str | None = None) -> "Figure":
    """A figure of ``names`` (default all) of ``res``.

    ``trajectory`` positions (T, 2) or (T, 3) m (or array-form poses) drawn on every panel;
    ``heights`` z (m) of the slices for spatial grids (the nearest grid levels are drawn).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = _names(res, names)
    if not names:
        raise ValueError("names: the result has nothing to plot")
    robot = res.robot
    grid = res.grid
    if robot.motion.dim == 2:
        cols = min(len(names), 3)
        rows = int(np.ceil(len(names) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 4.2 * rows), squeeze=False)
        for k, name in enumerate(names):
            ax = axes[k // cols][k % cols]
            if grid is not None and all(s > 1 for s in grid.shape):
                xs, ys = grid.axes()
                kx, ky = _stride(grid.shape[0], MAX_PIXELS), _stride(grid.shape[1], MAX_PIXELS)
                ix, iy = np.arange(0, grid.shape[0], kx), np.arange(0, grid.shape[1], ky)
                img = _sample(res, name, [ix, iy]).T
                hx, hy = kx * grid.step[0] / 2, ky * grid.step[1] / 2
                every = "" if kx == ky == 1 else f"(1 in {kx} x, 1 in {ky} y points drawn)"
                _panel(fig, ax, res, name, img, [xs[ix[0]] - hx, xs[ix[-1]] + hx, ys[iy[0]] - hy, ys[iy[-1]] + hy],
                       every)
            else:
                v = _values(res, name)
                P = res.positions
                if name in res.masks:
                    ax.scatter(P[:, 0], P[:, 1], c=np.where(v, "#2a9d8f", "#bbbbbb"), s=6)
                else:
                    sc = ax.scatter(P[:, 0], P[:, 1], c=v, s=6, cmap="viridis")
                    fig.colorbar(sc, ax=ax, shrink=0.85)
                ax.set_title(name, fontsize=9)
                ax.set_aspect("equal")
            _draw_frame(ax, robot)
            _draw_trajectory(ax, trajectory)
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            if k == 0 and trajectory is not None:
                ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=7, frameon=False)
        for k in range(len(names), rows * cols):
            axes[k // cols][k % cols].set_visible(False)
    else:
        fig = _plot_spatial(res, names, trajectory, heights)
    orient = ""
    if grid is not None and grid.orientation is not None:
        orient = (f", {grid.n_orientations} orientations (total-orientation workspace)" if grid.n_orientations > 1
                  else f", orientation {np.array2string(grid.orientation[0], precision=3)}")
    fig.suptitle(title or f"{robot.name}: workspace ({robot.motion.name}, {robot.n_cables} cables{orient})",
                 fontsize=11)
    fig.tight_layout()
    return fig


def _plot_spatial(res: ResultLike, names: list[str], trajectory: Any, heights: Any) -> "Figure":
    import matplotlib.pyplot as plt

    grid = res.grid
    robot = res.robot
    if grid is None:  # plain poses: a 3D scatter per name
        fig = plt.figure(figsize=(5 * len(names), 4.5))
        P = res.positions
        for k, name in enumerate(names):
            ax = fig.add_subplot(1, len(names), k + 1, projection="3d")
            v = _values(res, name)
            if name in res.masks:
                ax.scatter(P[v, 0], P[v, 1], P[v, 2], s=4, c="#2a9d8f")
            else:
                ax.scatter(P[:, 0], P[:, 1], P[:, 2], s=4, c=v, cmap="viridis")
            A = np.asarray(robot.anchors)
            ax.scatter(A[:, 0], A[:, 1], A[:, 2], marker="^", c="k")
            ax.set_title(name, fontsize=9)
        return fig
    xs, ys, zs = grid.axes()
    if heights is None:
        levels = sorted({0, len(zs) // 2, len(zs) - 1})
    else:
        levels = sorted({int(np.argmin(np.abs(zs - float(h)))) for h in heights})
    ncols = len(levels) + 1
    fig = plt.figure(figsize=(4.2 * ncols, 3.8 * len(names)))
    kx, ky = _stride(grid.shape[0], MAX_PIXELS), _stride(grid.shape[1], MAX_PIXELS)
    ix, iy = np.arange(0, grid.shape[0], kx), np.arange(0, grid.shape[1], ky)
    hx, hy = kx * grid.step[0] / 2, ky * grid.step[1] / 2
    extent = [xs[ix[0]] - hx, xs[ix[-1]] + hx, ys[iy[0]] - hy, ys[iy[-1]] + hy]
    every = "" if kx == ky == 1 else f"\n(1 in {kx} x, 1 in {ky} y points drawn)"
    # the 3D view: a subsample of at most MAX_3D_PER_AXIS points per axis
    sub = [np.arange(0, n, _stride(n, MAX_3D_PER_AXIS)) for n in grid.shape]
    PG = np.stack(np.meshgrid(xs[sub[0]], ys[sub[1]], zs[sub[2]], indexing="ij"), axis=-1).reshape(-1, 3)
    thinned = any(len(i) < n for i, n in zip(sub, grid.shape))
    for r, name in enumerate(names):
        slices = _sample(res, name, [ix, iy, np.array(levels)])  # every level in one pass over the chunks
        for c, lv in enumerate(levels):
            ax = fig.add_subplot(len(names), ncols, r * ncols + c + 1)
            img = slices[:, :, c].T
            _panel(fig, ax, res, name, img, extent, f"at z = {zs[lv]:.3g} m{every}")
            _draw_frame(ax, robot)
            _draw_trajectory(ax, trajectory)
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
        ax3 = fig.add_subplot(len(names), ncols, r * ncols + ncols, projection="3d")
        flat = _sample(res, name, sub).reshape(-1)
        note = " (subsampled)" if thinned else ""
        if name in res.masks:
            idx = np.flatnonzero(flat)
            ax3.scatter(PG[idx, 0], PG[idx, 1], PG[idx, 2], s=2, c="#2a9d8f", alpha=0.35)
            ax3.set_title(f"{name}: 3D view{note}", fontsize=9)
        else:
            idx = np.flatnonzero(np.isfinite(flat))
            ax3.scatter(PG[idx, 0], PG[idx, 1], PG[idx, 2], s=2, c=flat[idx], cmap="viridis", alpha=0.5)
            ax3.set_title(f"{name}: 3D view (finite values){note}", fontsize=9)
        if not idx.size:
            ax3.text2D(0.5, 0.5, _nothing(res, name), transform=ax3.transAxes, ha="center", va="center", fontsize=8)
        A = np.asarray(robot.anchors)
        ax3.scatter(A[:, 0], A[:, 1], A[:, 2], marker="^", c="k", s=25)
        if trajectory is not None:
            T = np.asarray(trajectory, dtype=float)
            ax3.plot(T[:, 0], T[:, 1], T[:, 2], color="crimson", lw=2)
        ax3.set_xlabel("x")
        ax3.set_ylabel("y")
        ax3.set_zlabel("z")
    return fig
