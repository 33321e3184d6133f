"""Interactive kinesthetic teaching in simulation (needs a display; not runnable headless).

Run with a display and GLFW: ``MUJOCO_GL=glfw python examples/04_interactive_kinesthetic_viewer.py``.
SPACE is the dead-man (press once to engage guide mode, again to release); then
drag the robot with the viewer's perturbation (double-click a link, Ctrl + right-drag to push).
The viewer writes the drag as a force on the link (``xfrc_applied``); the controller never
reads it: like the real robot, it estimates the resulting joint torques with its momentum
observer and the admittance turns the estimate into motion within the task's limits.
"""

import argparse

import numpy as np

from pakt_env.envs import PaktEnv

parser = argparse.ArgumentParser()
parser.add_argument("--task", default="peg", choices=["peg", "ram", "limit_fixture", "busbar"])
args = parser.parse_args()

env = PaktEnv(args.task, obs_mode="state", render_mode="human")
env.reset(seed=0)
SPACE = 32


def on_key(keycode: int) -> None:
    if keycode == SPACE:
        env.set_guiding(not env.guiding)
        print("guide mode", "ENGAGED" if env.guiding else "released")


viewer = env.launch_viewer(key_callback=on_key)
while viewer.is_running():
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))  # syncs the viewer
    if terminated or truncated:
        print("episode ended:", info["status"])
        env.reset()
