# A person at a real robot cell (pakt_env.operators.person.PersonSwitches): kinesthetic guidance
# while the dead-man switch is held (pakt_env.wrappers.DeadManGuidance; the momentum observer
# measures the push, nothing is injected), and a success key that labels frames while recording
# classifier data (pakt-train-classifier labels=person). Linux input devices (extra `teaching`):
# `python -m evdev.evtest` lists the device paths and key names. Interventions are the person's
# own: interventions=false (the simulated supervisor needs the simulator's ground truth).
name: person                # the operator's name (the group option)
switches:
  dead_man: {device: "", key: KEY_B}   # e.g. a USB foot pedal: /dev/input/by-id/usb-...-event-kbd
  success: {device: "", key: KEY_S}  # the key a person presses while the part is in (classifier labels)
