"""What a ``configure`` request builds on the control PC: the robot link of a backend (the
task's simulated robot, or a real FR3 / Panda under the run's control stack), after the request's
configuration is checked; and the kernels loaded before the server serves."""

from __future__ import annotations

import math

import numpy as np

from pakt_env.remote import protocol
from pakt_env.remote.protocol import ProtocolError

CONFIG_KEYS = ("task", "task_params", "controller", "controller_params", "robot_params", "plant_params",
               "gravity_by_robot", "physics_timestep")


def simulated_link(config: dict):
    """The MuJoCo backend: the task's simulated robot built from a ``configure`` message."""
    from pakt_env.backends.simulated import SimulatedRobot
    from pakt_env.robot import RobotParams
    from pakt_env.tasks import get_task

    task = get_task(config["task"], config["task_params"] or None)
    return SimulatedRobot(task, config["controller"], robot=RobotParams.load(**(config["robot_params"] or {})),
                          controller_params=config["controller_params"] or None,
                          plant_params=config["plant_params"] or None,
                          gravity_by_robot=bool(config["gravity_by_robot"]),
                          physics_timestep=float(config["physics_timestep"]))


def franka_link(config: dict, robot_ip: str | None, commanded_torque: bool = False, hardware_name: str = "fr3"):
    """A real Franka (``hardware_name`` ``fr3``: pylibfranka; ``panda``: panda-python): the run's
    stack with the robot compensating gravity, reset moves with ``conf/hardware/<name>.yaml``'s
    conservative limits. The client's plant settings (simulation only) are ignored."""
    from pakt_env.backends.franka import CollisionBehavior
    from pakt_env.backends.link import RealRobot, task_stack
    from pakt_env.config import load_config
    from pakt_env.control.limits import MotionLimits
    from pakt_env.control.params import ControllerParams
    from pakt_env.robot import PandaModel, RobotParams
    from pakt_env.tasks import get_task

    if not robot_ip:
        raise ProtocolError(f"the {hardware_name} backend needs the robot's address (pakt-control-server --robot-ip)")
    task = get_task(config["task"], config["task_params"] or None)
    hardware = load_config(f"hardware/{hardware_name}")
    robot = RobotParams.load(**{**(config["robot_params"] or {}), "torque_rate_limit": hardware["torque_rate_limit"]})
    stack, model = task_stack(task, config["controller"], robot, controller_params=config["controller_params"] or None,
                              gravity_by_robot=True)
    gravity_of = None
    if commanded_torque:  # a simulator whose tau_J mirrors the command: add the compensated gravity
        gravity_model = PandaModel(robot, payload=task.payload)
        gravity_of = lambda q: gravity_model.update(q, np.zeros(7)).g  # noqa: E731
    collision = CollisionBehavior.load(robot=hardware_name)
    if hardware_name == "panda":
        from pakt_env.backends.panda import PandaBackend

        backend = PandaBackend(robot_ip, collision=collision, torque_rate_limit=robot.torque_rate_limit,
                               gravity_of=gravity_of, reply_budget_s=hardware["reply_budget_s"])
    else:
        from pakt_env.backends.franka import FrankaBackend

        backend = FrankaBackend(robot_ip, collision=collision, torque_rate_limit=robot.torque_rate_limit,
                                gravity_of=gravity_of)
    link = RealRobot(stack, backend, model, robot.ticks_per_action,
                     reset_limits=MotionLimits.from_groups(**hardware["reset_limits"]),
                     reset_bandwidth=ControllerParams.load("pakt").reference_bandwidth,
                     tolerance=tuple(hardware["reset_tolerance"]), timeout_s=hardware["reset_timeout_s"])
    link.warm_up()  # load every compiled kernel of the loop before the robot waits for torques
    backend.start()
    stack.reset(backend.read_state())
    return link


def check_config(config: dict) -> None:
    """Refuse a ``configure.config`` with missing or unknown keys, or values that would stall or
    break the server, naming key and bound: ``physics_timestep`` within
    :data:`~pakt_env.remote.protocol.PHYSICS_TIMESTEP_BOUNDS` and an integer number of simulator
    steps per 1 ms tick; the groups must be objects (or null). The backend checks the rest."""
    missing = [k for k in CONFIG_KEYS if k not in config]
    unknown = [k for k in config if k not in CONFIG_KEYS]
    if missing or unknown:
        raise ProtocolError(f"configure.config: missing {missing}, unknown {unknown}")
    low, high = protocol.PHYSICS_TIMESTEP_BOUNDS
    dt = config["physics_timestep"]
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or not low <= dt <= high:
        raise ProtocolError(f"configure.config.physics_timestep must be a number in [{low:g}, {high:g}] s, got {dt!r}")
    substeps = 1e-3 / dt
    if abs(substeps - round(substeps)) > 1e-9 * substeps:
        raise ProtocolError(f"configure.config.physics_timestep must divide the 1 ms tick, got {dt!r}")
    for key in ("task_params", "controller_params", "robot_params", "plant_params"):
        if config[key] is not None and not isinstance(config[key], dict):
            raise ProtocolError(f"configure.config.{key} must be an object or null, got {type(config[key]).__name__}")
    for key in ("task", "controller"):
        if not isinstance(config[key], str):
            raise ProtocolError(f"configure.config.{key} must be a name, got {config[key]!r}")
    gravity = config["gravity_by_robot"]
    if not isinstance(gravity, bool):
        raise ProtocolError(f"configure.config.gravity_by_robot must be true or false, got {gravity!r}")


BACKENDS = {"mujoco": lambda config, options: simulated_link(config),
            "fr3": lambda config, options: franka_link(config, options.get("robot_ip"),
                                                       options.get("commanded_torque", False), "fr3"),
            "panda": lambda config, options: franka_link(config, options.get("robot_ip"),
                                                         options.get("commanded_torque", False), "panda")}
REAL_TIME_ONLY = ("fr3", "panda")  # a robot's clock does not wait for commands
SIMULATED = ("mujoco",)  # backends that report the simulator's ground truth (contact, task success)




def warm_kernels() -> None:
    """Load the stack's compiled kernels (both controller families) on a throwaway simulated
    robot before serving: the first use after an install compiles them (one
    to two minutes on 2 cores), which inside a request would outlast a client's timeout."""
    for controller in ("pakt", "c5"):
        link = simulated_link({"task": "peg", "task_params": None, "controller": controller, "controller_params": None,
                               "robot_params": None, "plant_params": None, "gravity_by_robot": False,
                               "physics_timestep": 5e-4})
        try:
            link.reset(*link.task.reset_tcp_pose())
            link.step(np.full(6, 0.1))
        finally:
            link.close()
