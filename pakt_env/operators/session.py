"""OperatorSession: an operator attached to a PaktEnv through its real interface.

Guide mode for ``kinesthetic`` (the simulated hand pushes the robot), the SpaceMouse wrapper for
``spacemouse``, and for a ``person`` at a real cell (:class:`~pakt_env.operators.person.Person`)
the dead-man switch (the person guides the robot by hand while holding it) or the person's
SpaceMouse or keyboard (a non-zero reading takes over and is the stored action; releasing hands
back). A person, not a rule, decides when; ``take_over`` (recording demonstrations) makes every
step the person's, a device at rest then holding the robot. For a simulated operator
``take_over()`` and ``hand_back()`` toggle who acts; with an intervention rule every step first
asks the :class:`~pakt_env.operators.InterventionMonitor` and toggles accordingly, from task
state only (TCP pose and the ground-truth contact force, never the controller's estimate). While
a SpaceMouse operator has taken over, a zero device reading holds the robot (a zero action) and
still counts as an intervention step. ``step`` adds
``info["executed_action"]`` (the interface's ``intervene_action`` when the operator acted, else
the policy action), ``info["takeover"]`` (an intervention event began at this step) and
``info["takeover_reason"]`` (the supervisor's rule that began it, one of
:data:`~pakt_env.operators.intervention.TAKEOVER_REASONS`; ``""`` otherwise and for a person).
(A Gymnasium wrapper, hence not re-exported by ``pakt_env.operators``, whose other modules
need no Gymnasium.)
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pakt_env.errors import ConfigError
from pakt_env.operators.devices import InputDevice, Switch
from pakt_env.operators.intervention import InterventionMonitor, InterventionRule
from pakt_env.operators.person import Person
from pakt_env.operators.simulated import HandModel, KinestheticOperator, SpaceMouseModel, SpaceMouseOperator
from pakt_env.wrappers import DeadManGuidance, GuideMode, SpaceMouseIntervention

OPERATORS = ("kinesthetic", "spacemouse", "person")


class OperatorSession(gym.Wrapper):
    """``operator``: ``kinesthetic``, ``spacemouse`` or ``person``; ``model``: its
    :class:`HandModel` / :class:`SpaceMouseModel` / :class:`Person` (None:
    ``conf/operator/<operator>.yaml``); ``rule``: when a simulated operator intervenes (None:
    only on explicit :meth:`take_over`); ``dead_man`` / ``device``: the person's switch (hand) or
    6-D device (spacemouse, keyboard) (None: opened from ``model``)."""

    def __init__(self, env, operator: str, seed: int, rule: InterventionRule | None = None,
                 model: HandModel | SpaceMouseModel | Person | None = None, dead_man: Switch | None = None,
                 device: InputDevice | None = None):
        if operator not in OPERATORS:
            raise ConfigError(f"unknown operator {operator!r}; valid: {', '.join(OPERATORS)}")
        self.kind, self.robot_env = operator, env.unwrapped
        self.person_device = False  # a person on a SpaceMouse or keyboard
        self.stand_in = None  # a rehearsal's simulated person (operator.stand_in)
        if operator == "person":
            if rule is not None:
                raise ConfigError("a person decides when to intervene (the dead-man switch or the device): "
                                 "interventions=false")
            self.operator = None
            person = model or Person.load()
            if person.stand_in:  # a rehearsal: a simulated person works the switches and the device
                from pakt_env.operators.stand_in import StandInPerson

                self.stand_in = StandInPerson(env, person.guides_by_hand, seed)
                dead_man = self.stand_in.switches()["dead_man"] if dead_man is None else dead_man
                device = self.stand_in if device is None else device
            if person.guides_by_hand:
                interface = DeadManGuidance(env, dead_man if dead_man is not None else person.open("dead_man"))
            else:
                self.person_device = True
                interface = SpaceMouseIntervention(env, device if device is not None else person.open_device())
        elif operator == "kinesthetic":
            interface = GuideMode(env)
            self.operator = KinestheticOperator(interface, hand=model, seed=seed)
        else:
            self.operator = SpaceMouseOperator(env, model=model, seed=seed, active=False)
            interface = SpaceMouseIntervention(env, self.operator)
        super().__init__(interface)
        if rule is not None and not self.robot_env.link.ground_truth:
            raise ConfigError("the simulated supervisor decides from the simulator's ground truth, which a robot "
                             "does not have: interventions=false on a robot (a person intervenes there)")
        self.monitor = InterventionMonitor(self.robot_env.task, rule) if rule is not None else None
        self.active = False
        self.device_held = False  # a person's device read non-zero at the last step

    def set_demo_time(self, mean_demo_steps: float | None) -> None:
        """The operator's mean demonstration length [steps], the supervisor's time budget
        (nothing without a supervisor or a known length)."""
        if mean_demo_steps is not None and self.monitor is not None:
            self.monitor.set_demo_time(mean_demo_steps)
        if self.stand_in is not None:
            self.stand_in.set_demo_time(mean_demo_steps)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.hand_back()
        self.device_held = False
        obs, info = self.env.reset(seed=seed, options=options)
        if self.operator is not None:
            self.operator.reset()
        if self.monitor is not None:
            self.monitor.reset(self.robot_env.state.tcp_p)
        return obs, info

    def random_state(self) -> dict | None:
        """The simulated operator's generator state (None for a person), for checkpoints."""
        return None if self.operator is None else self.operator.rng.bit_generator.state

    def set_random_state(self, state: dict | None) -> None:
        """Restore what :meth:`random_state` returned (None leaves the generator as it is)."""
        if state is not None and self.operator is not None:
            self.operator.rng.bit_generator.state = state

    def take_over(self) -> None:
        if self.kind == "person":
            self.active = self.person_device  # the dead-man switch, not this, engages the hand
            if self.stand_in is not None:
                self.stand_in.demonstrating = True
            return
        if not self.active:
            if self.kind == "kinesthetic":
                self.operator.engage(self.env)
            else:
                self.operator.reset()
                self.operator.active = True
            self.active = True

    def hand_back(self) -> None:
        if self.kind == "person":
            self.active = False
            if self.stand_in is not None:
                self.stand_in.demonstrating = False
        elif self.active:
            if self.kind == "kinesthetic":
                self.operator.release(self.env)
            else:
                self.operator.active = False
            self.active = False

    def step(self, policy_action):
        takeover = False
        if self.monitor is not None:
            state = self.robot_env.state  # the robot side's last report: TCP pose, ground-truth contact
            was_active = self.active
            if self.monitor.update(state.tcp_p, state.tcp_R, float(np.linalg.norm(state.contact_wrench[:3]))):
                self.take_over()
            else:
                self.hand_back()
            takeover = self.active and not was_active
        holding = self.active and (self.kind == "spacemouse" or self.person_device)
        obs, reward, terminated, truncated, info = self.env.step(np.zeros(6) if holding else policy_action)
        if self.person_device:  # a person's takeover: the device leaves rest
            info["takeover"] = info["intervention"] and not self.device_held
            self.device_held = info["intervention"]
        if holding and not info["intervention"]:  # zero reading: the operator holds the robot
            info["intervention"] = True
            info["intervene_action"] = np.zeros(6, np.float32)
        if self.kind != "person":  # the person's takeovers are the dead-man switch's presses or the device's
            info["takeover"] = takeover
        info["takeover_reason"] = self.monitor.reason if takeover and self.monitor is not None else ""
        info["executed_action"] = (info["intervene_action"] if info["intervention"]
                                   else np.asarray(policy_action, np.float32))
        return obs, reward, terminated, truncated, info
