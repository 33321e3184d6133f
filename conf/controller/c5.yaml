# C5 (HIL-SERL baseline): C3 with the pose error clipped per axis with signed asymmetric bounds.
# Clip values: paper appendix table "Baseline-versus-ours comparison". The error is
# e = desired - measured and is clipped to [-negative, +positive] per base axis.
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
