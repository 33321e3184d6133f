"""A scripted SpaceMouse demonstration through SpaceMouseIntervention (the HIL-SERL interface).

    python examples/03_spacemouse_demo.py --task ram --controller c5
"""

import argparse

import numpy as np

from pakt_env.envs import PaktEnv
from pakt_env.operators import SpaceMouseOperator
from pakt_env.wrappers import SpaceMouseIntervention

parser = argparse.ArgumentParser()
parser.add_argument("--task", default="peg", choices=["peg", "ram", "limit_fixture", "busbar"])
parser.add_argument("--controller", default="pakt", choices=["pakt", "c2", "c3", "c4", "c5"])
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args()

base = PaktEnv(args.task, controller=args.controller, obs_mode="state")
device = SpaceMouseOperator(base, seed=args.seed)  # a simulated device; PySpaceMouseDevice is the real one
env = SpaceMouseIntervention(base, device)
obs, info = env.reset(seed=args.seed)
device.reset()
interventions = 0
for step in range(base.task.episode_length):  # noqa: B007 (reported after the loop)
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))  # a zero "policy"
    interventions += info["intervention"]
    if terminated or truncated:
        break
print(f"{args.task} with {args.controller}: {info['status']} after {step + 1} steps "
      f"({0.1 * (step + 1):.1f} s), device active on {interventions} steps")
