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
plant:
  name: perfect
  armature: 0.0
  joint_damping: 0.0
  joint_friction:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  torque_delay_ticks: 0
  q_noise: 0.0
  dq_noise: 0.0
  payload_error: 0.0
  seed: 0
controller:
  name: pakt
  law: c1
  uses_reference_generator: true
  stiffness:
  - 3000.0
  - 3000.0
  - 3000.0
  - 300.0
  - 300.0
  - 300.0
  damping_factors:
  - 0.7
  - 0.7
  - 0.7
  - 0.7
  - 0.7
  - 0.7
  reference_bandwidth: 30.0
  admittance:
    mass:
    - 1.0
    - 1.0
    - 1.0
    - 0.1
    - 0.1
    - 0.1
    damping:
    - 100.0
    - 100.0
    - 100.0
    - 20.0
    - 20.0
    - 20.0
    stiffness:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
operator:
  name: person
  interface: hand
  switches:
    dead_man:
      device: ''
      key: KEY_B
    success:
      device: ''
      key: KEY_S
  spacemouse:
    deadzone: 0.05
    axis_signs:
    - 1
    - 1
    - 1
    - 1
    - 1
    - 1
  stand_in: true
  keyboard:
    device: ''
    gain: 0.5
cameras:
  name: link
num_demos: 20
obs: state
image_size: 128
server: tcp://127.0.0.1:5613
server_keys:
  server_public: /work/main/results/rehearsal/peg_P_second/keys/server.key
  client_secret: /work/main/results/rehearsal/peg_P_second/keys/policy-pc.key_secret
classifier: /work/main/results/rehearsal/peg_P_second/classifier/classifier.pt
seed: 0
out: /work/main/results/rehearsal/peg_P_second/demos.safetensors
task:
  name: peg
  episode_length: 150
  paper_action_scale:
  - 0.01
  - 0.02
  controller_action_scale:
    c5:
    - 0.01
    - 0.02
    pakt:
    - 0.006
    - 0.02
  action_scale: per_controller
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
    - 0.085
    - 0.1
    - 0.1
    - 0.2
