"""Controller and plant in separate processes: a fixed-layout UDP protocol, a plant server
paced to the wall clock and a controller client at a fixed rate (``docs/protocol.md``).

The in-process runner (:func:`cdpr.sim.simulate`) stays the reference: a two-process run
matches it with ``delay_steps=1`` (the command computed from the state at step ``k`` is
applied from step ``k + 1``).
"""

from .controller_client import ControllerClient, ControllerConfig, PlantRefused, PlantUnreachable, RealtimeRun
from .faults import FaultyLink
from .plant_server import PlantRecord, PlantServer, PlantServerConfig, safe_command
from .timing import TimingRecord, setup_realtime

__all__ = ["ControllerClient", "ControllerConfig", "FaultyLink", "PlantRecord", "PlantRefused", "PlantServer",
           "PlantServerConfig", "PlantUnreachable", "RealtimeRun", "TimingRecord", "safe_command", "setup_realtime"]
