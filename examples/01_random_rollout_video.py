"""Random-policy rollout on a PAKT task, saved as a video (headless, EGL).

    pip install -e ".[examples]"
    python examples/01_random_rollout_video.py --task ram --out outputs/random_ram.mp4
"""

import argparse
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np

import pakt_env  # noqa: F401  (registers the ids, selects EGL without a display)
from pakt_env.envs import ENV_IDS

parser = argparse.ArgumentParser()
parser.add_argument("--task", default="peg", choices=sorted(ENV_IDS.values()))
parser.add_argument("--steps", type=int, default=60)
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--out", default="outputs/random_rollout.mp4")
args = parser.parse_args()

env_id = {task: env_id for env_id, task in ENV_IDS.items()}[args.task]
env = gym.make(env_id, obs_mode="pixels", render_mode="rgb_array", image_size=128)
obs, info = env.reset(seed=args.seed)
rng = np.random.default_rng(args.seed)
frames = []
for _ in range(args.steps):
    obs, reward, terminated, truncated, info = env.step(rng.uniform(-0.5, 0.5, 6))
    # Overview camera (256 x 256) beside the two 128 x 128 wrist cameras stacked.
    wrists = np.concatenate([obs["wrist_1"], obs["wrist_2"]], axis=0)
    frames.append(np.concatenate([env.render(), wrists], axis=1))
    if terminated or truncated:
        break
out = Path(args.out)
out.parent.mkdir(parents=True, exist_ok=True)
imageio.mimsave(out, frames, fps=10)
print(f"wrote {len(frames)} frames to {out} (status at the end: {info['status']})")
