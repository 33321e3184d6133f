# Simulated kinesthetic operator through GuideMode (pakt_env.operators.KinestheticOperator).
# A human hand guiding a robot; values fixed from first principles before any comparison run.
name: kinesthetic           # the operator's name (the group option)
hand:
  # Arm endpoint stiffness of a relaxed-to-moderately co-contracted arm is 200-1000 N/m
  # (Mussa-Ivaldi et al. 1985; Burdet et al. 2001).
  stiffness: 400.0          # [N/m]
  damping: 50.0             # [N s/m], near critical for a ~1.5 kg hand/forearm: 2 sqrt(400 * 1.5)
  rot_stiffness: 15.0       # [Nm/rad]
  rot_damping: 0.5          # [Nm s/rad]
  max_force: 15.0           # [N], comfortable sustained guiding force 10-20 N
  max_torque: 1.5           # [Nm]
  reaction_delay: 0.15      # [s], visuo-motor reaction time
  tremor_force: 0.3         # [N] amplitude per axis, physiological tremor
  tremor_torque: 0.01       # [Nm] amplitude per axis
  tremor_band: [8.0, 12.0]  # [Hz]
