# The simulated plant's fidelity effects (pakt_env.backends.PlantFidelity), all off: the plant
# is the controller's own rigid-body model (the default). Each effect acts in the plant only.
name: perfect               # the plant option's name
armature: 0.0                          # [kg m^2] reflected rotor inertia per joint (MuJoCo joint armature)
joint_damping: 0.0                     # [Nm s/rad] viscous joint friction
joint_friction: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # [Nm] Coulomb joint friction (MuJoCo frictionloss)
torque_delay_ticks: 0                  # commanded torques applied this many 1 ms ticks late
q_noise: 0.0                           # [rad] std of white noise on the measured joint angles
dq_noise: 0.0                          # [rad/s] std of white noise on the measured joint velocities
payload_error: 0.0                     # [kg] unmodelled extra mass at the TCP (the model does not know it)
seed: 0                                # of the measurement noise
