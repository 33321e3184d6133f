# The simulated supervisor (pakt_env.operators.InterventionRule): when the operator takes over
# during training and when it hands back. Decided once per 10 Hz step.
corridor: 0.015           # [m] around the approach-align-insert path
stall_steps: 20           # steps without min_progress toward the goal
min_progress: 0.001       # [m]
max_force: 20.0           # [N] on the estimated contact force
handback_fraction: 0.3    # hand back within corridor * handback_fraction of the path, part in the hole
min_takeover_steps: 10    # a human correction lasts about a second
