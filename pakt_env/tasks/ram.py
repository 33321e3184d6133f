"""RAM insertion: a DIMM-like stick (70 x 2 x 30 mm, gripped across its thickness) into the
designated slot of a socket row of four slots at 10 mm pitch; each slot is 72 x 3 mm (0.5 mm
clearance per side) and 8 mm deep. Entering a neighbour slot is a real failure."""

from pakt_env.tasks.base import InsertionTask
from pakt_env.tasks.geometry import Box, Hole

SLOT_PITCH = 0.010

RAM = InsertionTask(
    name="ram",
    part=(Box((0.0, 0.0, 0.005), (0.035, 0.001, 0.015)),),  # bottom edge 20 mm below the TCP
    pins=(0,),
    pin_holes=(1,),
    holes=tuple(Hole(0.0, (i - 1) * SLOT_PITCH, 0.036, 0.0015) for i in range(4)),
    slab_half=(0.05, 0.04),
    slab_thickness=0.008,
    site=(0.5, 0.0, 0.05),
    part_mass=0.02,
    success_depth=0.007,
    approach_height=0.02,
)
