agent:
  hidden:
  - 256
  - 256
  n_critics: 2
  gamma: 0.97
  tau: 0.005
  lr: 0.0003
  init_temperature: 0.01
  target_entropy: null
  std_min: 1.0e-05
  std_max: 5.0
  critic_actor_ratio: 2
  entropy_backup: false
  actor_critic_reduction: mean
  reward_bias: 0.0
  image_features: cached
  encoder_weights: null
  num_spatial_blocks: 8
  bottleneck: 256
  proprio_dim: 64
  crop_padding: 4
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
  name: kinesthetic
condition: pakt
obs: pixels
image_size: 128
device: auto
mode: sync
async_frames_per_batch: 1
seed: 0
num_demos: 20
demos_path: null
max_env_steps: 300
max_gradient_steps: 1000000
batch_size: 256
demo_fraction: 0.5
buffer_capacity: 5000
training_starts: 100
updates_per_step: 1
publish_interval: 50
eval_period: 1000000
eval_rollouts: 5
checkpoint_period: 5000
interventions: true
classifier: null
final_eval_trials: 5
progress: false
task:
  name: peg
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
