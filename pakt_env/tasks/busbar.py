"""Busbar: a 120 x 20 x 4 mm bar, held by a standoff, with two 5 mm square tabs 100 mm apart
that go into two 6 mm square holes of the tray (0.5 mm clearance per side), 8 mm deep. The long
lever turns a small yaw error into a large error at the tabs: the final insertion is precise."""

from pakt_env.tasks.base import InsertionTask
from pakt_env.tasks.geometry import Box, Hole

BUSBAR = InsertionTask(
    name="busbar",
    part=(
        Box((0.0, 0.0, 0.0), (0.005, 0.005, 0.010)),  # standoff in the fingers
        Box((0.0, 0.0, 0.012), (0.060, 0.010, 0.002)),  # bar
        Box((-0.050, 0.0, 0.018), (0.0025, 0.0025, 0.004)),  # tabs
        Box((0.050, 0.0, 0.018), (0.0025, 0.0025, 0.004)),
    ),
    pins=(2, 3),
    pin_holes=(0, 1),
    holes=(Hole(-0.050, 0.0, 0.003, 0.003), Hole(0.050, 0.0, 0.003, 0.003)),
    slab_half=(0.08, 0.04),
    slab_thickness=0.008,
    site=(0.5, 0.0, 0.05),
    part_mass=0.06,
    success_depth=0.007,
    approach_height=0.02,
)
