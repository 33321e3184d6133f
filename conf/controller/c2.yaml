# C2: f = -D(Lambda, K, zeta) xdot + K e. Damping design, no inertia compensation, no desired
# velocity, raw 10 Hz target. Paper table "Variations of controllers".
name: c2                    # the controller's name (the group option, env keyword controller=)
law: c2                     # the control law the stack runs (c1 | c2 | hilserl)
uses_reference_generator: false  # whether targets pass the jerk/acceleration/velocity-limited reference generator
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]  # K [N/m, Nm/rad]
damping_factors: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]  # zeta, double diagonalization
