# Simulated SpaceMouse operator through SpaceMouseIntervention (pakt_env.operators.SpaceMouseOperator).
# An operator on a 3Dconnexion SpaceMouse; values fixed from first principles before any comparison run.
name: spacemouse
device:
  gain: 0.5                 # proportional, per normalized unit of error: poles of z^2 - z + 0.5 stay
                            # inside the unit circle with one policy step of delay
  deadzone: 0.05            # the device's mechanical deadzone, fraction of full deflection
  reaction_delay_steps: 1   # 100 ms, predictive visual tracking
  noise: 0.03               # hand noise, fraction of full deflection
  # Visual acuity at the wrist cameras' range: errors below 0.1 mm / 2 mrad are not corrected;
  # larger ones get at least a nudge just past the deadzone (people pulse the cap).
  acuity: [1.0e-4, 2.0e-3]  # [m, rad]
  nudge: 0.03
