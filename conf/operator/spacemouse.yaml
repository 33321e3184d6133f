# Simulated SpaceMouse operator through SpaceMouseIntervention (pakt_env.operators.SpaceMouseOperator).
# An operator on a 3Dconnexion SpaceMouse; values fixed from first principles before any comparison run.
name: spacemouse            # the operator's name (the group option)
device:
  gain: 0.5                 # proportional, per normalized unit of error: poles of z^2 - z + 0.5 stay
                            # inside the unit circle with one policy step of delay
  # A visible error that persists makes the operator push the cap further: +5 % of the error per
  # step (integral time gain / integral_gain = 10 steps = 1 s), up to full deflection. Against a
  # response that lags and leaks (the crossover model: a human adds lag/integral action until the
  # loop looks like K/s), e.g. HIL-SERL's controller, whose damped-pseudo-inverse nullspace term
  # pulls the TCP back toward the start posture, a purely proportional operator stalls short of
  # the goal; added after the first pilot attempt, in which the proportional operator could not
  # finish RAM, limit-fixture or busbar demonstrations under C5 (issue 12 notes).
  integral_gain: 0.05
  integral_limit: 1.0       # bound of the accumulated push, fraction of full deflection
  deadzone: 0.05            # the device's mechanical deadzone, fraction of full deflection
  reaction_delay_steps: 1   # 100 ms, predictive visual tracking
  noise: 0.03               # hand noise, fraction of full deflection
  # Visual acuity at the wrist cameras' range: errors below 0.1 mm / 2 mrad are not corrected;
  # larger ones get at least a nudge just past the deadzone (people pulse the cap).
  acuity: [1.0e-4, 2.0e-3]  # [m, rad]
  nudge: 0.03               # a visible error deflects the cap at least deadzone + nudge (fraction of full deflection)
