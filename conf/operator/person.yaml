# A person at a real robot cell (pakt_env.operators.person.Person). How the person intervenes
# (interface): `hand` guides the robot by hand while the dead-man switch is held
# (pakt_env.wrappers.DeadManGuidance; the momentum observer measures the push, nothing is
# injected): the paper's P condition; `spacemouse` drives it with a 3Dconnexion SpaceMouse
# (pakt_env.wrappers.SpaceMouseIntervention: a non-zero reading takes over and is the stored
# action, releasing the cap hands back; extra `spacemouse`): the B and H conditions;
# `keyboard` drives it with keys of a Linux input device where no SpaceMouse is at hand. The
# success key labels frames while recording classifier data (pakt-train-classifier labels=person).
# Linux input devices (extra `teaching`): `python -m evdev.evtest` lists the device paths and key
# names. Interventions are the person's own: interventions=false (the simulated supervisor needs
# the simulator's ground truth).
name: person                # the operator's name (the group option)
interface: hand             # hand | spacemouse | keyboard
switches:
  dead_man: {device: "", key: KEY_B}   # e.g. a USB foot pedal: /dev/input/by-id/usb-...-event-kbd
  success: {device: "", key: KEY_S}  # the key a person presses while the part is in (classifier labels)
spacemouse:                 # interface=spacemouse
  deadzone: 0.05            # fraction of full deflection read as zero (the cap at rest)
  axis_signs: [1, 1, 1, 1, 1, 1]  # device x, y, z, roll, pitch, yaw onto the TCP frame (+1 or -1 each)
stand_in: false             # rehearsal only: a simulated person works the switches and the device from a
                            # simulated pakt-control-server's truth (its hand push: the server's --simulated-person)
keyboard:                   # interface=keyboard: w/s x, a/d y, r/f z, i/k rx, j/l ry, u/o rz
  device: ""                # input device path, e.g. /dev/input/by-id/usb-...-event-kbd
  gain: 0.5                 # deflection per held key, fraction of full deflection
