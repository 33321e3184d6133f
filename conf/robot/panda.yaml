# Franka Emika Panda (7 DoF, Franka Hand held rigid). Frames: base = world, TCP = panda_hand_tcp
# (+ tcp_offset in the TCP frame). Units: SI (m, rad, N, Nm, s).
urdf: example-robot-data/robots/panda_description/urdf/panda.urdf  # URDF, resolved inside the installed example-robot-data package
tcp_frame: panda_hand_tcp   # the TCP frame of the model (poses, twists and wrenches are about it)
tcp_offset: [0.0, 0.0, 0.0]          # [m] extra translation of the TCP, expressed in panda_hand_tcp
# Reset / nullspace configuration [rad]: elbow up, hand pointing down (SRDF "default" pose).
home_q: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
# Franka datasheet limits, enforced by the torque safety layer.
joint_torque_limit: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]   # [Nm]
torque_rate_limit: 1000.0                                          # [Nm/s]
control_rate_hz: 1000                                              # controller ticks per second
policy_rate_hz: 10                                                 # actions per second
# Not in the paper (it gives no values): joint-space nullspace impedance that keeps the elbow
# near home_q, and the bandwidth of the generalized-momentum observer.
nullspace_stiffness: 10.0       # [Nm/rad]
nullspace_damping: 2.0          # [Nm s/rad]
observer_gain: 100.0            # [1/s], first-order estimate of tau_ext with time constant 10 ms
hold_damping: 5.0               # [Nm s/rad] joint damping of the safety layer's hold torque
