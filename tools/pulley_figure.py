"""Draw the pulley model of docs/pulleys.md into docs/figures/pulley_model.png.

Usage: ``.venv/bin/python tools/pulley_figure.py [OUTPUT.png]``.  Every point of the figure
is computed by :func:`cdpr.pulleys.pulley_geometry` (nothing is drawn from a second copy of
the formulas): left, the wheel's plane (axis, wheel, wrap angle, exit point, free segment,
the unit vector u and the derivative's directions n and t); right, the swivel in 3-D (the
wheel turns about the axis to the plane of B; the swivel angle from the reference f).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cdpr._files import atomic_path  # noqa: E402
from cdpr.pulleys import pulley_geometry, swivel_references  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures" / "pulley_model.png"


def plane_panel(ax) -> None:
    """The wheel's plane: coordinates along a (x) and e (y)."""
    A, a, r = np.zeros(2), np.array([1.0, 0.0]), 1.0
    B = np.array([-0.9, 3.2])
    g = pulley_geometry([A], [a], [r], [B])
    M, C, u, n = g.centers[0, 0], g.exit_points[0, 0], g.units[0, 0], g.normals[0, 0]
    beta, free = g.wrap_angles[0, 0], g.free_lengths[0, 0]
    t = -u
    ax.plot([-2.2, 0.0], [0.0, 0.0], color="0.35", lw=2.5)  # the cable arriving along the axis
    ax.plot([0.0, 2.0], [0.0, 0.0], color="0.6", lw=1, ls="-.")
    ax.annotate("", xy=(-0.9, 0.0), xytext=(-1.7, 0.0), arrowprops=dict(arrowstyle="->", color="0.35", lw=2))
    ax.text(2.05, -0.05, "swivel axis", va="top", ha="right", fontsize=9, color="0.4")
    theta = np.linspace(0, 2 * np.pi, 200)
    ax.plot(M[0] + r * np.cos(theta), M[1] + r * np.sin(theta), color="tab:blue", lw=1)
    wrap = np.linspace(0.0, beta, 100)  # C(s) = A + r sin(s) a + r (1 - cos s) e
    ax.plot(r * np.sin(wrap), r * (1 - np.cos(wrap)), color="k", lw=2.5)
    ax.plot([C[0], B[0]], [C[1], B[1]], color="k", lw=2.5)
    ax.plot([A[0], B[0]], [A[1], B[1]], color="tab:red", lw=1, ls="--")
    ax.text(-0.72, 1.5, "point anchor\n|B - A|", color="tab:red", fontsize=8, ha="right")
    for P, name, off in [(A, "A", (0.08, -0.3)), (M, "M", (0.1, -0.05)), (C, "C", (0.12, 0.05)),
                         (B, "B", (0.12, 0.0))]:
        ax.plot(*P, "o", color="k", ms=4)
        ax.text(P[0] + off[0], P[1] + off[1], name, fontsize=11)
    arrows = [(A, a, "a", "0.2"), (A + np.array([0.35, 0.0]), np.array([0.0, 1.0]), "e", "tab:green"),
              (B - 0.15 * n, u, "u", "tab:purple"), (C, n, "n", "tab:orange"), (C - 0.15 * n, t, "t", "tab:brown")]
    for P, v, name, color in arrows:
        ax.annotate("", xy=P + 0.7 * v, xytext=P, arrowprops=dict(arrowstyle="->", color=color, lw=1.6))
        ax.text(*(P + 0.8 * v + np.array([0.05, 0.0])), name, color=color, fontsize=11)
    arc = np.linspace(-np.pi / 2, -np.pi / 2 + beta, 60)
    ax.plot(M[0] + 0.35 * np.cos(arc), M[1] + 0.35 * np.sin(arc), color="tab:blue", lw=1)
    ax.text(M[0] + 0.12, M[1] - 0.3, r"$\beta$", color="tab:blue", fontsize=12)
    ax.plot([M[0], A[0]], [M[1], A[1]], color="tab:blue", lw=0.8, ls=":")
    ax.plot([M[0], C[0]], [M[1], C[1]], color="tab:blue", lw=0.8, ls=":")
    ax.text(0.1, 3.6, rf"$l = r\beta + |B - C|$ = {r:.0f}$\cdot${beta:.2f} + {free:.2f}", fontsize=10)
    ax.text(0.1, 3.25, r"$dl/dB = t = -u$", fontsize=10)
    ax.text(0.1, 2.9, r"$du/dB = -(n n^T/|B-C| + \sin\beta/\rho\; b b^T)$", fontsize=10)
    ax.text(0.1, 2.55, r"$b = a \times e$ (out of the page)", fontsize=10)
    ax.set_title("the wheel's plane (contains the axis a and B)", fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlim(-2.3, 3.2)
    ax.set_ylim(-0.6, 3.8)
    ax.axis("off")


def swivel_panel(fig) -> None:
    """3-D: the axis vertical (the cable arrives travelling down), B off the axis."""
    ax = fig.add_subplot(1, 2, 2, projection="3d")
    A, a, r = np.zeros(3), np.array([0.0, 0.0, -1.0]), 0.45
    B = np.array([0.9, -1.2, -1.6])
    g = pulley_geometry([A], [a], [r], [B])
    e, M, C = g.swivel[0, 0], g.centers[0, 0], g.exit_points[0, 0]
    beta, phi = g.wrap_angles[0, 0], g.swivel_angles[0, 0]
    f = swivel_references([a])[0]
    ax.plot([0, 0], [0, 0], [1.0, -2.0], color="0.6", lw=1, ls="-.")
    ax.plot([0, 0], [0, 0], [0.35, 0.0], color="0.35", lw=2.5)
    s = np.linspace(0, 2 * np.pi, 120)
    wheel = M[None, :] + r * (np.cos(s)[:, None] * a + np.sin(s)[:, None] * e)
    ax.plot(*wheel.T, color="tab:blue", lw=1)
    wrap = np.linspace(0, beta, 60)
    arc = A + r * np.sin(wrap)[:, None] * a + r * (1 - np.cos(wrap))[:, None] * e
    ax.plot(*arc.T, color="k", lw=2.5)
    ax.plot(*np.stack([C, B]).T, color="k", lw=2.5)
    for P, name in [(A, "A"), (M, "M"), (C, "C"), (B, "B")]:
        ax.scatter(*P, color="k", s=10)
        ax.text(*(P + np.array([0.05, 0.05, 0.05])), name, fontsize=10)
    top = np.array([0.0, 0.0, 0.6])  # the swivel angle drawn above the pulley, about the axis
    ring = np.linspace(0, phi, 40)
    b0 = np.cross(a, f)
    ring_pts = top + 0.45 * (np.cos(ring)[:, None] * f + np.sin(ring)[:, None] * b0)
    ax.plot(*ring_pts.T, color="tab:green", lw=1.2)
    for v, name in [(f, "f (swivel angle 0)"), (e, "e")]:
        ax.quiver(*top, *(0.8 * v), color="tab:green", arrow_length_ratio=0.15, lw=1.5)
        ax.text(*(top + 0.9 * v), name, color="tab:green", fontsize=9)
    ax.quiver(*(top + np.array([0, 0, 0.25])), *(0.25 * a), color="0.2", arrow_length_ratio=0.3, lw=1.5)
    ax.text(*(top + np.array([0.05, 0.05, 0.15])), "a", color="0.2", fontsize=10)
    mid = top + 0.55 * (np.cos(phi / 2) * f + np.sin(phi / 2) * b0)
    ax.text(*mid, r"$\varphi$", color="tab:green", fontsize=12)
    ax.plot(*np.stack([M, M + 0.6 * e]).T, color="tab:green", lw=1, ls=":")
    ax.set_title(rf"the swivel: $\varphi$ = {np.degrees(phi):.0f} deg about a, from f", fontsize=10)
    ax.set_box_aspect((1, 1, 1.2))
    ax.set_xlim(-0.4, 1.2)
    ax.set_ylim(-1.4, 0.4)
    ax.set_zlim(-2.0, 1.0)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.view_init(elev=16, azim=-125)


def main(out: Path = OUT) -> Path:
    fig = plt.figure(figsize=(11, 5.2))
    plane_panel(fig.add_subplot(1, 2, 1))
    swivel_panel(fig)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT))
