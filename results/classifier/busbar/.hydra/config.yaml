num_positives: 1500
num_negatives: 3000
heldout_positives: 300
heldout_negatives: 600
image_size: 128
iterations: 100
batch_size: 256
lr: 0.0003
threshold: 0.85
encoder_weights: null
seed: 0
task:
  name: busbar
  episode_length: 150
  action_scale:
  - 0.01
  - 0.02
  reset_xy_range: 0.02
  reset_yaw_range: 0.05
  reference_limits:
    translation_velocity:
    - -0.09
    - 0.1
    translation_acceleration:
    - -0.9
    - 1.0
    rotation_velocity:
    - -0.18
    - 0.2
    rotation_acceleration:
    - -1.8
    - 2.0
    translation_jerk: 10000.0
    rotation_jerk: 10000.0
