# Paper appendix tables "Task-specific configuration" and "Task-specific reference-generator limits".
name: ram                   # the task's name (+task=, the env id's task)
episode_length: 200            # [steps at 10 Hz]
paper_action_scale: [0.005, 0.02]  # [m, rad] per unit action (translation, rotation), the paper's table
controller_action_scale:       # [m, rad] per conf/controller name, for action_scale: per_controller
  c5: [0.006, 0.02]            # the action-scale study's per-controller defaults
  pakt: [0.005, 0.02]          # (docs/experiments/action-scale.md); unnamed: the paper's
action_scale: per_controller   # in use: per_controller, paper, or [m, rad] for every controller
reset_xy_range: 0.02           # [m], uniform +-
reset_yaw_range: 0.05          # [rad], uniform +-
reference_limits:              # signed [min, max] per axis group, base axes
  translation_velocity: [-0.045, 0.05]       # [m/s]
  translation_acceleration: [-0.45, 0.50]   # [m/s^2]
  rotation_velocity: [-0.18, 0.20]          # [rad/s]
  rotation_acceleration: [-1.8, 2.0]        # [rad/s^2]
  translation_jerk: 10000.0                 # [m/s^3], symmetric
  rotation_jerk: 10000.0                    # [rad/s^3], symmetric
# Workspace safety box (not in the paper; HIL-SERL clips every commanded pose to a per-task box):
# every policy target and the guide-mode admittance pose are clipped to it, for every controller.
# About the goal (fully inserted) TCP pose, base axes: position offsets [m], then the rotation
# vector of R R_goal^T [rad]. Reset spread +-2 cm / +-0.05 rad plus 2 cm / 0.15 rad of margin.
workspace:
  low: [-0.04, -0.04, -0.003, -0.1, -0.1, -0.2]
  high: [0.04, 0.04, 0.07, 0.1, 0.1, 0.2]
