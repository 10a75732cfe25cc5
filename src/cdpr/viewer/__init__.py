"""An interactive 3-D viewer of cable robots in the browser (viser), and its screenshots.

``cdpr view ROBOT|MODEL|CASE|RESULT_DIR`` serves it; ``pip install -e '.[viewer]'``
brings viser.  The parts:

* :mod:`cdpr.viewer.scene`: what is drawn, pure NumPy (cable segments, a sagging cable's
  catenary, the pulleys' wheels and the cable wrapped on them, colours by
  tension, the stiffness ellipsoid of ``sym(K)`` and the LBSC bound); no server;
* :mod:`cdpr.viewer.sources`: what the command is pointed at (robot, model, case, result);
* :mod:`cdpr.viewer.server`: :class:`Viewer`, the viser scene and its controls;
* :mod:`cdpr.viewer.browser`: headless Chromium over the DevTools protocol, for
  ``--screenshot`` and the tests.

viser is imported only when a :class:`Viewer` is built.
"""

from __future__ import annotations

from typing import Any

from .scene import RobotScene, cable_segments, robot_scene, static_wrench, stiffness_ellipsoid, tension_colors
from .sources import ViewSource, load_result_path, resolve_view_source, robot_for_result

__all__ = [
    "RobotScene", "ViewSource", "Viewer", "cable_segments", "load_result_path", "resolve_view_source",
    "robot_for_result", "robot_scene", "screenshot", "static_wrench", "stiffness_ellipsoid", "tension_colors",
]


def __getattr__(name: str) -> Any:  # Viewer and screenshot import viser: only on demand
    if name in ("Viewer", "screenshot"):
        from . import server

        return getattr(server, name)
    raise AttributeError(f"module 'cdpr.viewer' has no attribute {name!r}")
