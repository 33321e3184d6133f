# Every fidelity effect on, with values of a Franka's order of magnitude (sources per line).
# For the plant-fidelity study; not the default (the study shows what each effect does).
name: franka                # the plant option's name
armature: 0.1                          # [kg m^2] MuJoCo Menagerie's Panda model declares armature 0.1 on every arm joint
joint_damping: 0.0                     # [Nm s/rad] no identified viscous value found; the identified model below has none
# [Nm] half the sigmoid amplitudes phi_1 of the friction model identified by Gaz et al., "Dynamic
# identification of the Franka Emika Panda robot...", RA-L 2019 (their public model code), as a
# symmetric Coulomb approximation. The real Franka's torque controller compensates most of it.
joint_friction: [0.273, 0.436, 0.320, 0.640, 0.420, 0.152, 0.282]
torque_delay_ticks: 1                  # libfranka applies a command computed from one 1 ms state in the next cycle
q_noise: 1.0e-5                        # [rad] our assumption of the encoders' order (not a datasheet value)
dq_noise: 1.0e-3                       # [rad/s] our assumption for the differentiated velocity (not a datasheet value)
payload_error: 0.1                     # [kg] a part 100 g heavier than the model's payload (our choice)
seed: 0                     # of the measurement noise
