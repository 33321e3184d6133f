"""franka-sim on 127.0.0.1 for tests (runs in franka-sim's own environment, never imported by
the suite): ``--q0`` where the arm stands at start, ``--enforce`` the FCI's communication and
motion checks; a stdin line ``push fx fy fz`` applies that force [N] at the end-effector body
(``zero`` lets go), which the robot's own estimate ignores and our observer must find."""

import argparse
import sys
import threading

import franka_sim.mujoco_franka_sim as mfs
import numpy as np

parser = argparse.ArgumentParser()
parser.add_argument("--enforce", action="store_true")
parser.add_argument("--q0", help="7 joint angles [rad], comma-separated")
args = parser.parse_args()
if args.q0:
    mfs.ARM_INITIAL_Q = np.array([float(v) for v in args.q0.split(",")])  # where the robot stands when the test starts
from franka_sim import FrankaSimServer  # noqa: E402 (after the initial pose is set)

server = FrankaSimServer(host="127.0.0.1", enable_gripper=False, enforce_comm_constraints=args.enforce,
                         enforce_motion_limits=args.enforce)



def pushes():
    for line in sys.stdin:
        parts = line.split()
        if parts and parts[0] in ("push", "zero"):
            sim = server.physics_sim
            force = [float(v) for v in parts[1:4]] if parts[0] == "push" else [0.0, 0.0, 0.0]
            sim.data.xfrc_applied[sim.ee_body_id, :3] = np.array(force)
            print("pushed", force, flush=True)


threading.Thread(target=pushes, daemon=True).start()
print("franka-sim starting", flush=True)
server.start()
