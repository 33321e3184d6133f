"""What an install gives: the base distribution is the env, the controller stack and the control
server (what a robot's control PC installs, with the ``fr3`` extra), and training needs the ``rl``
extra. Checked on the installed distribution's metadata and by running the env with the training
stack blocked."""

import subprocess
import sys
from importlib.metadata import requires

from packaging.requirements import Requirement

TRAINING_STACK = {"torch", "torchrl", "tensordict", "hydra-core", "tensorboard", "safetensors"}


def _requirements() -> tuple[set[str], dict[str, set[str]]]:
    base, extras = set(), {}
    for line in requires("pakt"):
        req = Requirement(line)
        marker = str(req.marker) if req.marker else ""
        if "extra ==" not in marker:
            base.add(req.name)
            continue
        extra = marker.split("extra ==")[1].strip().strip("'\"")
        extras.setdefault(extra, set()).add(req.name)
    return base, extras


def test_the_base_install_and_the_control_pc_extra_need_no_torch():
    base, extras = _requirements()
    assert base.isdisjoint(TRAINING_STACK), base & TRAINING_STACK
    assert {"mujoco", "gymnasium", "pin", "pyzmq"} <= base
    assert TRAINING_STACK <= extras["rl"]
    assert extras["fr3"].isdisjoint(TRAINING_STACK) and "pylibfranka" in extras["fr3"]


def test_the_env_runs_without_the_training_stack_and_training_names_the_missing_extra():
    blocked = ("import sys\nfor name in ('torch', 'torchrl', 'tensordict', 'hydra', 'safetensors'):\n"
               "    sys.modules[name] = None\n")
    code = ("import gymnasium as gym, numpy as np, pakt_env\n"
            "env = gym.make('PAKT-Peg-v0', obs_mode='state')\n"
            "start, _ = env.reset(seed=0)\n"
            "obs, *_ = env.step(np.array([1, 0, 0, 0, 0, 0], dtype=np.float32))\n"
            "moved = obs['tcp_pose'][0] - start['tcp_pose'][0]\n"
            "print('env ok' if np.isfinite(obs['tcp_pose']).all() and moved > 1e-3 else f'moved {moved}')\n"
            "import pakt_rl.demo_file  # the file format needs no training stack\n"
            "try:\n"
            "    import pakt_rl.cli\n"
            "except ImportError as error:\n"
            "    print(error)\n")
    out = subprocess.run([sys.executable, "-c", blocked + code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "env ok"
    assert "pip install 'pakt[rl]'" in lines[1] and "torch" in lines[1]
