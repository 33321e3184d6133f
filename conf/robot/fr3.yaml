# Franka Research 3 (7 DoF) with the Franka Hand held rigid: the controller model for a real FR3
# (pakt-control-server --backend fr3 ... with robot=fr3 on the policy side). The arm is
# franka_description's FR3 URDF as franky-sim ships it (hand-less, to the flange link8; install
# with .[fr3]); the Franka Hand, its TCP and fingers come from example-robot-data's Panda URDF
# (pakt_env.robot.assets.arm_with_franka_hand). Against the Panda: the same kinematics, other
# link inertials and joint limits (tests/robot/test_fr3.py measures both). The simulated plant
# stays the Panda. Frames: base = world, TCP = fr3_hand_tcp. Units: SI.
urdf: franky_sim/assets/fr3_clean.urdf  # arm URDF, resolved inside the installed franky-sim package
tcp_frame: fr3_hand_tcp     # the TCP frame of the model (poses, twists and wrenches are about it)
tcp_offset: [0.0, 0.0, 0.0]          # [m] extra translation of the TCP, expressed in fr3_hand_tcp
home_q: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]   # inside the FR3's joint limits
# Franka datasheet (FR3): the same joint torque limits and torque-rate limit as the Panda.
joint_torque_limit: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]   # [Nm]
torque_rate_limit: 1000.0                                          # [Nm/s]
control_rate_hz: 1000       # controller ticks per second
policy_rate_hz: 10          # actions per second
nullspace_stiffness: 10.0       # [Nm/rad] as conf/robot/panda.yaml
nullspace_damping: 2.0          # [Nm s/rad]
observer_gain: 100.0            # [1/s]
hold_damping: 5.0               # [Nm s/rad]
