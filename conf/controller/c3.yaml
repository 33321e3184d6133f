# C3: f = -D xdot + K e with hand-set diagonal damping, as in serl_franka_controllers
# (HIL-SERL): quaternion-vector orientation error, first-order target filter, kinematic nullspace.
# Values: paper appendix table "Baseline-versus-ours comparison", column "Baseline".
name: c3                    # the controller's name (the group option, env keyword controller=)
law: hilserl                # the control law the stack runs (c1 | c2 | hilserl)
uses_reference_generator: false  # whether targets pass the jerk/acceleration/velocity-limited reference generator
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]   # [N/m, Nm/rad]
damping: [89.0, 89.0, 89.0, 7.0, 7.0, 7.0]                 # [N s/m, Nm s/rad]
target_filter: 0.005           # per-tick blend factor of the target pose (tau ~ 0.2 s at 1 kHz)
integral_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # K_i [N/m, Nm/rad] per summed tick error (0: no integral term)
integral_clamp: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]  # |sum of per-tick errors| bound (no dt, as serl)
clip: null                  # per-axis pose-error clip {positive, negative} [m, rad]; null: none (C5 sets it)
