"""A scripted kinesthetic demonstration: the simulated hand guides the robot through GuideMode.

The operator's wrench (spring-damper hand, saturation, tremor, reaction delay) acts on the
simulated robot at 1 kHz; the controller only sees its own estimate of it. The stored actions
are the guided steps as normalized policy actions.

    python examples/02_kinesthetic_demo.py --task busbar --seed 0
"""

import argparse
import io
from pathlib import Path

import numpy as np

from pakt_env.envs import PaktEnv
from pakt_env.io import atomic_write_bytes
from pakt_env.operators import KinestheticOperator
from pakt_env.wrappers import GuideMode

parser = argparse.ArgumentParser()
parser.add_argument("--task", default="peg", choices=["peg", "ram", "limit_fixture", "busbar"])
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--out", default="outputs/kinesthetic_demo.npz")
args = parser.parse_args()

env = GuideMode(PaktEnv(args.task, obs_mode="state"))
operator = KinestheticOperator(env, seed=args.seed)
obs, info = env.reset(seed=args.seed)
operator.engage(env)  # press the dead-man and start pushing
poses, actions, wrenches = [obs["tcp_pose"]], [], []
for step in range(env.unwrapped.task.episode_length):  # noqa: B007 (reported after the loop)
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))  # the action is ignored
    poses.append(obs["tcp_pose"])
    actions.append(info["intervene_action"])
    wrenches.append(info["ext_wrench_estimate"])
    if terminated or truncated:
        break
operator.release(env)
print(f"{args.task}: {info['status']} after {step + 1} steps = {0.1 * (step + 1):.1f} s of demonstration; "
      f"peak estimated hand/contact force {np.abs(np.array(wrenches)[:, :3]).max():.1f} N; "
      f"saturation in the last step: {info['saturation']}")
buf = io.BytesIO()
np.savez(buf, tcp_pose=np.array(poses), intervene_action=np.array(actions), ext_wrench_estimate=np.array(wrenches))
atomic_write_bytes(Path(args.out), buf.getvalue())
print(f"saved {args.out}")
