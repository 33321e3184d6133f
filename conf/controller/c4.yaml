# C4: C3 + integral term (error summed every tick with no dt and clamped, as serl_franka_controllers).
# The paper reports integral gains 0/0 for its baseline and no value for C4; the gains below are
# our choice: at the clamp the integral adds 3 N / 0.9 Nm, about 1 mm / 3 mrad of stiffness offset.
name: c4                    # the controller's name (the group option, env keyword controller=)
law: hilserl                # the control law the stack runs (c1 | c2 | hilserl)
uses_reference_generator: false  # whether targets pass the jerk/acceleration/velocity-limited reference generator
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]  # [N/m, Nm/rad]
damping: [89.0, 89.0, 89.0, 7.0, 7.0, 7.0]  # [N s/m, Nm s/rad]
target_filter: 0.005        # per-tick blend factor of the target pose
integral_gain: [30.0, 30.0, 30.0, 3.0, 3.0, 3.0]  # K_i [N/m, Nm/rad] per summed tick error
integral_clamp: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]  # |sum of per-tick errors| bound (no dt, as serl)
clip: null                  # per-axis pose-error clip [m, rad]; null: none
