"""Plants and co-simulation: the own plant, the MuJoCo virtual prototype, the runner."""

from .disturbance import ConstantDisturbance, Disturbance, NoDisturbance, SinusoidDisturbance, disturbance_from_dict
from .events import EVENT_KINDS, CableEvent
from .mjcf import robot_to_mjcf
from .plant import OwnPlant, Plant, PlantDiverged
from .result import SimulationResult
from .runner import simulate

__all__ = [
    "CableEvent", "EVENT_KINDS", "ConstantDisturbance", "Disturbance", "MujocoChainPlant", "MujocoPlant",
    "NoDisturbance", "OwnPlant", "Plant", "PlantDiverged", "SimulationResult", "SinusoidDisturbance",
    "disturbance_from_dict", "make_plant", "robot_to_mjcf", "simulate",
]


def __getattr__(name):
    if name == "MujocoPlant":  # imported on demand: MuJoCo loads a native library
        from .mujoco_plant import MujocoPlant

        return MujocoPlant
    if name == "MujocoChainPlant":
        from .mujoco_chain import MujocoChainPlant

        return MujocoChainPlant
    raise AttributeError(name)


def make_plant(kind: str, robot, winch_mode: str = "force", step: float = 1e-4, disturbance=None) -> Plant:
    """A plant by name: ``own`` or ``mujoco`` (a robot with sagging cables: the MuJoCo plant
    whose sagging cables are lumped-mass chains, :class:`~.mujoco_chain.MujocoChainPlant`)."""
    if kind == "own":
        return OwnPlant(robot, winch_mode, step, disturbance)
    if kind == "mujoco" and robot.has_sag:
        from .mujoco_chain import MujocoChainPlant

        return MujocoChainPlant(robot, winch_mode, step, disturbance)
    if kind == "mujoco":
        from .mujoco_plant import MujocoPlant

        return MujocoPlant(robot, winch_mode, step, disturbance)
    raise ValueError(f"unknown plant {kind!r}; expected 'own' or 'mujoco'")
