# C3: f = -D xdot + K e with hand-set diagonal damping, as in serl_franka_controllers
# (HIL-SERL): quaternion-vector orientation error, first-order target filter, kinematic nullspace.
# Values: paper appendix table "Baseline-versus-ours comparison", column "Baseline".
name: c3
law: hilserl
uses_reference_generator: false
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]   # [N/m, Nm/rad]
damping: [89.0, 89.0, 89.0, 7.0, 7.0, 7.0]                 # [N s/m, Nm s/rad]
target_filter: 0.005           # per-tick blend factor of the target pose (tau ~ 0.2 s at 1 kHz)
integral_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
integral_clamp: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]  # |sum of per-tick errors| bound (no dt, as serl)
clip: null
