"""Geometry builders for the insertion tasks: boxes only (MuJoCo's box-box collision is exact
and stable), a grasped part made of boxes, and a slab with rectangular through-holes.

Frames: part boxes are given in the TCP frame (z along the tool, pointing away from the hand,
i.e. down at the nominal pose); fixture features in the task-site frame (world-aligned, origin
at the centre of the slab's top face). Sizes are half-extents [m], as MuJoCo's. The builders
import MuJoCo when called: the task data (boxes, holes, goal poses, safety box) is usable on a
control PC without it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import mujoco
# Contact of part and fixture (both geoms carry it, so MuJoCo's mixing keeps it): 2 ms time
# constant (4 physics steps at 0.5 ms: stable), critically damped; impedance 0.99 -> 0.999
# within 0.5 mm of penetration. Measured: < 0.02 mm penetration under a 15 N push, no drift at
# rest (tests/tasks/test_tasks.py).
CONTACT_SOLREF = (0.002, 1.0)
CONTACT_SOLIMP = (0.99, 0.999, 0.0005, 0.5, 2.0)


@dataclass(frozen=True)
class Box:
    """Axis-aligned box: centre ``pos`` and half-extents ``half`` [m] in its owner's frame."""

    pos: tuple[float, float, float]
    half: tuple[float, float, float]

    def bottom_corners(self) -> np.ndarray:
        """The four corners of the face at ``+z`` (the leading face of a pin), (4, 3)."""
        c, h = np.asarray(self.pos), np.asarray(self.half)
        return np.array([c + [sx * h[0], sy * h[1], h[2]] for sx in (-1, 1) for sy in (-1, 1)])


@dataclass(frozen=True)
class Hole:
    """Rectangular through-hole of the slab: centre ``(x, y)`` and half-extents [m]."""

    x: float
    y: float
    half_x: float
    half_y: float

    def contains(self, xy: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether points ``xy`` (..., 2) in the site frame lie inside the hole (+ ``tol``)."""
        return (np.abs(xy[..., 0] - self.x) <= self.half_x + tol) & (
            np.abs(xy[..., 1] - self.y) <= self.half_y + tol
        )


def add_part(spec: mujoco.MjSpec, tcp_body: str, boxes: tuple[Box, ...], mass: float,
             play: float = 0.0, rgba=(0.9, 0.9, 0.95, 1.0)) -> mujoco.MjsBody:
    import mujoco

    from pakt_env.backends.mujoco_plant import ROBOT_CONAFFINITY, ROBOT_CONTYPE

    """Attach the grasped part to the TCP body. ``play`` [m] > 0 lets it slide in the TCP
    x/y plane within +-play on stiff springs (a part that is held but not clamped)."""
    parent = spec.body(tcp_body)
    part = parent.add_body(name="part")
    if play > 0:
        for axis, name in (((1, 0, 0), "part_play_x"), ((0, 1, 0), "part_play_y")):
            part.add_joint(
                name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, range=[-play, play],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE, stiffness=[2000.0, 0, 0], damping=[20.0, 0, 0],
            )
    volumes = np.array([8 * np.prod(b.half) for b in boxes])
    for i, (box, vol) in enumerate(zip(boxes, volumes)):
        part.add_geom(
            name=f"part_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=box.pos, size=box.half,
            mass=mass * vol / volumes.sum(),
            contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY, rgba=rgba, condim=4,
            solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP,
        )
    return part


def slab_boxes(half_x: float, half_y: float, thickness: float, holes: tuple[Hole, ...]) -> list[Box]:
    """Decompose a slab (top face at z = 0) with rectangular through-holes into boxes: cut at
    every hole edge and keep the grid cells that no hole covers."""
    xs = sorted({-half_x, half_x, *(h.x + s * h.half_x for h in holes for s in (-1, 1))})
    ys = sorted({-half_y, half_y, *(h.y + s * h.half_y for h in holes for s in (-1, 1))})
    boxes = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        for y0, y1 in zip(ys[:-1], ys[1:]):
            centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
            if any(h.contains(centre) for h in holes):
                continue
            boxes.append(Box(((x0 + x1) / 2, (y0 + y1) / 2, -thickness / 2),
                             ((x1 - x0) / 2, (y1 - y0) / 2, thickness / 2)))
    return boxes


def add_fixture(spec: mujoco.MjSpec, site: np.ndarray, half_x: float, half_y: float,
                thickness: float, holes: tuple[Hole, ...], base_height: float,
                rgba=(0.25, 0.45, 0.3, 1.0)) -> mujoco.MjsBody:
    import mujoco

    from pakt_env.backends.mujoco_plant import ENV_CONAFFINITY, ENV_CONTYPE

    """Static fixture: a base board from the table (z = 0) to the slab's underside, and the
    slab with holes on top; the slab's top-face centre is at ``site`` (world)."""
    body = spec.worldbody.add_body(name="fixture", pos=site)
    base_top = -thickness
    if base_height > 0:
        body.add_geom(name="fixture_base", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, base_top - base_height / 2],
                      size=[half_x + 0.02, half_y + 0.02, base_height / 2], rgba=(0.35, 0.3, 0.25, 1),
                      contype=ENV_CONTYPE, conaffinity=ENV_CONAFFINITY, condim=4,
                      solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP)
    for i, box in enumerate(slab_boxes(half_x, half_y, thickness, holes)):
        body.add_geom(name=f"fixture_slab_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=box.pos, size=box.half, rgba=rgba,
                      contype=ENV_CONTYPE, conaffinity=ENV_CONAFFINITY, condim=4,
                      solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP)
    return body


def look_at_quat(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a MuJoCo camera at ``eye`` looking at ``target`` (camera -z
    toward the target, +y toward ``up``), all in the parent frame."""
    back = eye - target
    z = back / np.linalg.norm(back)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x, y, z]).ravel())
    return quat
