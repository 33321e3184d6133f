# C2: f = -D(Lambda, K, zeta) xdot + K e. Damping design, no inertia compensation, no desired
# velocity, raw 10 Hz target. Paper table "Variations of controllers".
name: c2
law: c2
uses_reference_generator: false
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]
damping_factors: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7]
