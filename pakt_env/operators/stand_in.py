"""A simulated person standing in for the real one at a cell's rehearsal (``operator=person
operator.stand_in=true`` against a simulated ``pakt-control-server``).

It works the person's own devices, from what a person at the cell sees: the simulator's truth
in the server's state reports (the TCP pose, the contact force, the task's success test). The
dead-man switch and the SpaceMouse are taken over by the supervisor's rule
(:class:`~pakt_env.operators.intervention.InterventionMonitor`, ``conf/supervisor``), and held
throughout a demonstration; the SpaceMouse is deflected as the simulated SpaceMouse operator does
(:class:`~pakt_env.operators.simulated.SpaceMouseOperator`); the success key is pressed while
the task's test says success. The hand's push is not here: the server's simulated person pushes
the robot inside the server's physics while the dead-man switch holds guide mode
(``pakt-control-server --simulated-person``), and the stack measures it through its observer, as
on a robot. The truth only presses keys: the learner's reward stays the classifier's.
"""

from __future__ import annotations

import numpy as np

from pakt_env.errors import ConfigError
from pakt_env.operators.devices import ScriptedSwitch
from pakt_env.operators.intervention import InterventionMonitor, InterventionRule
from pakt_env.operators.simulated import SpaceMouseModel, SpaceMouseOperator


class StandInPerson:
    """The stand-in on ``env`` (a :class:`~pakt_env.envs.PaktEnv` served by a simulated
    server); ``hand``: the person guides by hand (the server must push: ``--simulated-person``)
    or else drives the SpaceMouse. ``switches()`` and ``device`` are read once per env step by
    the person's interface, each read is the person's decision for that step."""

    def __init__(self, env, hand: bool, seed: int, rule: InterventionRule | None = None,
                 spacemouse: SpaceMouseModel | None = None):
        self.env = env.unwrapped
        if not self.env.link.ground_truth:
            raise ConfigError("operator.stand_in rehearses a cell on a simulated robot, whose truth the stand-in "
                             "sees: server= a pakt-control-server with the mujoco backend")
        if hand and not getattr(self.env.link, "server_info", {}).get("simulated_person"):
            raise ConfigError("a stand-in guiding by hand needs a server that pushes the robot: start "
                             "pakt-control-server with --simulated-person")
        self.hand = hand
        self.monitor = InterventionMonitor(self.env.task, rule or InterventionRule.load())
        self.spacemouse = SpaceMouseOperator(env, model=spacemouse, seed=seed, active=False)
        self.demonstrating = False  # set by the session while a demonstration is recorded
        self.taking_over = False
        self._episode_steps = -1

    def set_demo_time(self, mean_demo_steps: float | None) -> None:
        if mean_demo_steps is not None:
            self.monitor.set_demo_time(mean_demo_steps)

    def _decide(self) -> bool:
        """Whether the person acts at this step (once per step, before it)."""
        state = self.env.state
        if self.env.steps == 0 and self._episode_steps != 0:  # a new episode: the person's view starts over
            self.monitor.reset(state.tcp_p)
            self.spacemouse.reset()
        self._episode_steps = self.env.steps
        watching = self.monitor.update(state.tcp_p, state.tcp_R, float(np.linalg.norm(state.contact_wrench[:3])))
        acting = self.demonstrating or watching
        if acting and not self.taking_over:
            self.spacemouse.reset()
        self.taking_over = acting
        return acting

    def read(self) -> np.ndarray:
        """The SpaceMouse: deflected toward the path while the person acts, at rest otherwise."""
        if not self._decide():
            return np.zeros(6)
        self.spacemouse.active = True
        return self.spacemouse.read()

    def switches(self) -> dict[str, ScriptedSwitch]:
        """The ``dead_man`` switch (held while the person acts) and the ``success`` key (held
        while the task's test says success)."""
        return {"dead_man": ScriptedSwitch(self._decide),
                "success": ScriptedSwitch(lambda: bool(self.env.state.success))}
