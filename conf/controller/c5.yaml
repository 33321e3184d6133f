# C5 (HIL-SERL baseline): C3 with the pose error clipped per axis with signed asymmetric bounds.
# Clip values: paper appendix table "Baseline-versus-ours comparison". As in serl_franka_controllers
# the error is measured - desired, clipped to [-negative, +positive] per base axis: "positive"
# (serl's clip_x ...) bounds the pull toward a target in -x, "negative" (clip_neg_x ...) toward +x.
name: c5                    # the controller's name (the group option, env keyword controller=)
law: hilserl                # the control law the stack runs (c1 | c2 | hilserl)
uses_reference_generator: false  # whether targets pass the jerk/acceleration/velocity-limited reference generator
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]  # [N/m, Nm/rad]
damping: [89.0, 89.0, 89.0, 7.0, 7.0, 7.0]  # [N s/m, Nm s/rad]
target_filter: 0.005        # per-tick blend factor of the target pose
integral_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # K_i (the paper's baseline: none)
integral_clamp: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]  # |sum of per-tick errors| bound (no dt, as serl)
clip:
  positive: [0.0075, 0.0016, 0.0055, 0.010, 0.025, 0.005]   # [m, rad] for +x, +y, +z, +rx, +ry, +rz
  negative: [0.0020, 0.0016, 0.0050, 0.010, 0.025, 0.005]   # [m, rad] magnitudes for -x ... -rz
