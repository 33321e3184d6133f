# The simulated supervisor (pakt_env.operators.InterventionRule): when the operator takes over
# during training and when it hands back, decided once per 10 Hz step from task state only
# (TCP pose, episode time, ground-truth contact force), never from a controller's own force
# estimate, so that it decides alike for every condition. Fixed before any comparison run.
corridor: 0.015             # [m] take over when the TCP leaves this corridor around the approach-align-insert path
handback_fraction: 0.3      # ... and hand back once it is within corridor * handback_fraction again
stall_steps: 20             # take over after 2 s without min_progress toward the goal
min_progress: 0.001         # [m]
time_budget_factor: 3.0     # take over (to the end) once the episode has used this multiple of the operator's
                            # own mean demonstration time
max_contact_force: 60.0     # [N] ground-truth contact force far above normal insertion contact (~10-30 N) ...
unsafe_steps: 3             # ... for this many consecutive steps counts as unsafe: take over
min_takeover_steps: 3       # hand back as soon as no trigger is active, but not before this many steps
