# A real FR3 behind pakt-control-server --backend fr3 (pakt_env.backends.franka).
# set_collision_behavior thresholds: libfranka's examples (setDefaultBehavior). Above "upper" the
# robot stops with a reflex (reported; recovery only on an explicit `recover`), above "lower" it
# reports contact. Raise them deliberately for tasks that press harder; the supervisor's unsafe
# contact trigger (conf/supervisor) is a separate, simulated-only rule.
collision:
  lower_torque: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]   # [Nm]
  upper_torque: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]   # [Nm]
  lower_force: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0]          # [N, Nm]
  upper_force: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0]          # [N, Nm]
# Our safety layer's torque-rate bound on the robot [Nm/s]: 5 % inside libfranka's 1000 Nm/s, whose
# excess the robot answers with controller_torque_discontinuity (the simulated plant keeps 1000).
torque_rate_limit: 950.0
# Reset moves (to the randomized reset pose) through a reference generator with these limits,
# far below the tasks' own (conf/task/*: reference_limits), for every controller.
reset_limits:
  translation_velocity: [-0.05, 0.05]       # [m/s]
  translation_acceleration: [-0.25, 0.25]   # [m/s^2]
  rotation_velocity: [-0.25, 0.25]          # [rad/s]
  rotation_acceleration: [-1.0, 1.0]        # [rad/s^2]
  translation_jerk: 10000.0                 # [m/s^3], symmetric (as the tasks: a low jerk bound with the
                                            # generator's bandwidth makes it cycle about the goal)
  rotation_jerk: 10000.0                    # [rad/s^3], symmetric
reset_tolerance: [0.02, 0.1]                # [m, rad]: a move that comes to rest farther from the pose faults
reset_timeout_s: 15.0       # [s] a reset move still moving after this long faults
