# C4: C3 + integral term (error summed every tick with no dt and clamped, as serl_franka_controllers).
# The paper reports integral gains 0/0 for its baseline and no value for C4; the gains below are
# our choice: at the clamp the integral adds 3 N / 0.9 Nm, about 1 mm / 3 mrad of stiffness offset.
name: c4
law: hilserl
uses_reference_generator: false
stiffness: [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0]
damping: [89.0, 89.0, 89.0, 7.0, 7.0, 7.0]
target_filter: 0.005
integral_gain: [30.0, 30.0, 30.0, 3.0, 3.0, 3.0]
integral_clamp: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]
clip: null
