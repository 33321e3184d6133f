robot:
  urdf: example-robot-data/robots/panda_description/urdf/panda.urdf
  tcp_frame: panda_hand_tcp
  tcp_offset:
  - 0.0
  - 0.0
  - 0.0
  home_q:
  - 0.0
  - -0.785398
  - 0.0
  - -2.356194
  - 0.0
  - 1.570796
  - 0.785398
  joint_torque_limit:
  - 87.0
  - 87.0
  - 87.0
  - 87.0
  - 12.0
  - 12.0
  - 12.0
  torque_rate_limit: 1000.0
  control_rate_hz: 1000
  policy_rate_hz: 10
  nullspace_stiffness: 10.0
  nullspace_damping: 2.0
  observer_gain: 100.0
  hold_damping: 5.0
cameras:
  name: link
operator:
  name: person
  switches:
    dead_man:
      device: ''
      key: KEY_B
    success:
      device: ''
      key: KEY_S
labels: simulated
server: null
server_keys: null
max_label_steps: 20000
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
  name: ram
  episode_length: 200
  action_scale:
  - 0.005
  - 0.02
  reset_xy_range: 0.02
  reset_yaw_range: 0.05
  reference_limits:
    translation_velocity:
    - -0.045
    - 0.05
    translation_acceleration:
    - -0.45
    - 0.5
    rotation_velocity:
    - -0.18
    - 0.2
    rotation_acceleration:
    - -1.8
    - 2.0
    translation_jerk: 10000.0
    rotation_jerk: 10000.0
  workspace:
    low:
    - -0.04
    - -0.04
    - -0.003
    - -0.1
    - -0.1
    - -0.2
    high:
    - 0.04
    - 0.04
    - 0.07
    - 0.1
    - 0.1
    - 0.2
