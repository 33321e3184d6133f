"""FMB-style peg insertion: a 20 mm square peg into a 22 mm square hole (2 mm clearance on the
width, as the paper's ~2 mm on the diameter), 25 mm deep. The peg is held with +-0.5 mm of
play in the fingers, like the paper's 3D-printed peg that "can move slightly"."""

from pakt_env.tasks.base import InsertionTask
from pakt_env.tasks.geometry import Box, Hole

PEG = InsertionTask(
    name="peg",
    part=(Box((0.0, 0.0, 0.015), (0.010, 0.010, 0.030)),),  # top 15 mm inside the fingers
    pins=(0,),
    pin_holes=(0,),
    holes=(Hole(0.0, 0.0, 0.011, 0.011),),
    slab_half=(0.06, 0.06),
    slab_thickness=0.025,
    site=(0.5, 0.0, 0.05),
    part_mass=0.03,
    success_depth=0.020,
    approach_height=0.02,
    play=0.0005,
)
