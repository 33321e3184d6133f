# C5 (HIL-SERL baseline): C3 with the pose error clipped per axis with signed asymmetric bounds.
# Clip values: paper appendix table "Baseline-versus-ours comparison". As in serl_franka_controllers
# the error is measured - desired, clipped to [-negative, +positive] per base axis: "positive"
# (serl's clip_x ...) bounds the pull toward a target in -x, "negative" (clip_neg_x ...) toward +x.
name: c5
law: hilserl
uses_reference_generator: false
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]
damping: [89.0, 89.0, 89.0, 7.0, 7.0, 7.0]
target_filter: 0.005
integral_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
integral_clamp: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]
clip:
  positive: [0.0075, 0.0016, 0.0055, 0.010, 0.025, 0.005]   # [m, rad] for +x, +y, +z, +rx, +ry, +rz
  negative: [0.0020, 0.0016, 0.0050, 0.010, 0.025, 0.005]   # [m, rad] magnitudes for -x ... -rz
