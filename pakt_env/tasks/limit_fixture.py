"""Limit fixture: a 50 x 30 x 17 mm fixture block with two 6 mm square locating pins (10 mm
long, 30 mm apart) into two 7.5 mm square holes of a tray (0.75 mm clearance per side). The
paper's geometry is proprietary; this keeps its character: locating features, limited
clearance, seated when the block rests on the tray."""

from pakt_env.tasks.base import InsertionTask
from pakt_env.tasks.geometry import Box, Hole

LIMIT_FIXTURE = InsertionTask(
    name="limit_fixture",
    part=(
        # Block from 5 mm above to 12 mm below the TCP: its underside clears the fingertips
        # (which reach 9.5 mm below the TCP).
        Box((0.0, 0.0, 0.0035), (0.025, 0.015, 0.0085)),
        Box((-0.015, 0.0, 0.017), (0.003, 0.003, 0.005)),  # locating pins
        Box((0.015, 0.0, 0.017), (0.003, 0.003, 0.005)),
    ),
    pins=(1, 2),
    pin_holes=(0, 1),
    holes=(Hole(-0.015, 0.0, 0.00375, 0.00375), Hole(0.015, 0.0, 0.00375, 0.00375)),
    slab_half=(0.06, 0.05),
    slab_thickness=0.010,
    site=(0.5, 0.0, 0.05),
    part_mass=0.08,
    success_depth=0.009,
    approach_height=0.02,
)
