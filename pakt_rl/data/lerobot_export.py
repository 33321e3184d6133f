"""``pakt-export-lerobot``: a PAKT demonstration file as a LeRobot dataset (format v3.0).

Features per frame (fps = 10, one frame per env step):

=================================  =============  ===================================================
feature                            shape, dtype   meaning
=================================  =============  ===================================================
observation.state                  (12,) float32  ``tcp_pose`` x, y, z [m], yaw, pitch, roll [rad] and
                                                  ``tcp_vel`` [m/s, rad/s] (decoded, not normalized)
observation.images.wrist_1 / _2    (S, S, 3)      the wrist cameras (pixel demonstrations only),
                                                  ``video`` (default) or ``image``
action                             (6,) float32   normalized body-frame action in [-1, 1]
next.reward                        (1,) float32   1 on success
next.done                          (1,) bool      the episode ended (success or timeout)
complementary_info.is_intervention (1,) bool      a human (the operator) acted
=================================  =============  ===================================================

Episodes are the file's demonstrations; the task string is ``"<task>: <operator> demonstration"``.
LeRobot does not install beside PAKT's torch pin (``lerobot`` 0.4.4, the last release for Python
3.11, needs ``torch<2.11``), so this module runs in an environment of its own with LeRobot's
dataset library: ``lerobot`` (``lerobot.datasets``) or the standalone ``lerobot-dataset``
release of the same code (module ``ledataset``), and PAKT installed without dependencies: it
imports only NumPy, safetensors and :mod:`pakt_rl.data.demo_file` (README "Datasets").
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from pakt_env.errors import ConfigError, command_line
from pakt_rl.data.demo_file import decode_state, read_demo_file

CAMERAS = ("wrist_1", "wrist_2")  # the order of the ``pixels`` field (pakt_env.envs.pakt_env.CAMERAS)
STATE_NAMES = ["x", "y", "z", "yaw", "pitch", "roll", "vx", "vy", "vz", "wx", "wy", "wz"]
ACTION_NAMES = ["dx", "dy", "dz", "rx", "ry", "rz"]
FPS = 10


def lerobot_dataset_class():
    """LeRobot's ``LeRobotDataset`` from ``lerobot`` or the standalone ``lerobot-dataset``."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except ImportError:
        try:
            from ledataset.datasets.lerobot_dataset import LeRobotDataset
        except ImportError:
            raise ConfigError("the LeRobot export needs LeRobot's dataset library in this environment "
                              "(README 'Datasets': lerobot or lerobot-dataset)") from None
    return LeRobotDataset


def features(image_size: int | None, images: str) -> dict:
    out = {
        "observation.state": {"dtype": "float32", "shape": (12,), "names": STATE_NAMES},
        "action": {"dtype": "float32", "shape": (6,), "names": ACTION_NAMES},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
        "complementary_info.is_intervention": {"dtype": "bool", "shape": (1,), "names": None},
    }
    if image_size:
        for cam in CAMERAS:
            out[f"observation.images.{cam}"] = {"dtype": images, "shape": (image_size, image_size, 3),
                                                "names": ["height", "width", "channels"]}
    return out


def export(demo_file: str | Path, out: str | Path, repo_id: str | None = None, images: str = "video"):
    """Write the demonstrations of ``demo_file`` as a LeRobot dataset under ``out`` (a new
    folder) and return the opened dataset."""
    if images not in ("video", "image"):
        raise ConfigError(f"images must be 'video' or 'image', got {images!r}")
    arrays, meta, episodes = read_demo_file(demo_file)
    out = Path(out)
    if out.exists():
        raise ConfigError(f"{out} exists; LeRobot writes a new dataset folder")
    pixels = arrays.get("pixels")
    LeRobotDataset = lerobot_dataset_class()
    dataset = LeRobotDataset.create(repo_id or f"pakt/{meta['task']}_{meta['operator']}", fps=FPS, root=out,
                                    robot_type="franka_panda", features=features(meta["image_size"] if pixels
                                                                                 is not None else None, images),
                                    use_videos=images == "video")
    state = decode_state(arrays["observation"], meta["encoder"])
    done = arrays["terminated"] | arrays["truncated"]
    task = f"{meta['task']}: {meta['operator']} demonstration"
    for episode in episodes:
        for i in range(episode["start"], episode["start"] + episode["length"]):
            frame = {"observation.state": state[i], "action": arrays["action"][i],
                     "next.reward": np.array([arrays["reward"][i]], np.float32),
                     "next.done": np.array([done[i]]),
                     "complementary_info.is_intervention": np.array([arrays["intervention"][i]]), "task": task}
            if pixels is not None:
                for k, cam in enumerate(CAMERAS):
                    frame[f"observation.images.{cam}"] = pixels[i, k]
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return dataset


@command_line("pakt-export-lerobot")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("demos", help="a demos.safetensors file (pakt-record-demos, or a pakt-train run folder's)")
    parser.add_argument("--out", required=True, help="new folder for the LeRobot dataset")
    parser.add_argument("--repo-id", default=None, help="dataset id (default: pakt/<task>_<operator>)")
    parser.add_argument("--images", choices=("video", "image"), default="video",
                        help="store the wrist cameras as videos (LeRobot's default) or as PNG frames")
    args = parser.parse_args(argv)
    os.environ.setdefault("HF_HUB_OFFLINE", "1")  # a local dataset: never ask the hub
    dataset = export(args.demos, args.out, args.repo_id, args.images)
    print(f"{dataset.meta.total_episodes} episodes, {dataset.meta.total_frames} frames at {FPS} fps -> {args.out}")


if __name__ == "__main__":
    main()
