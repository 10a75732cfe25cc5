"""The ``cdpr`` command line: a thin face over the library.

Every command reports bad input as one line on stderr and exits with status 2; no
traceback reaches the user.  The group and its helpers are in :mod:`._base`; the commands
by subject in :mod:`.robots`, :mod:`.runs`, :mod:`.views`, :mod:`.planning`, :mod:`.calibration` and
:mod:`.realtime` (importing them registers them on the group).
"""

from . import calibration, planning, realtime, robots, runs, sweep, views  # noqa: F401  (registers the commands)
from ._base import CliError, friendly, main, resolve_robot

__all__ = ["main", "CliError", "friendly", "resolve_robot"]

if __name__ == "__main__":  # pragma: no cover
    main()
