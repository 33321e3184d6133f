"""The one Panda URDF that both the Pinocchio model and the MuJoCo plant are built from.

Source: the URDF that the PyPI package ``example-robot-data`` installs under its cmeel prefix
(identified inertials, STL collision meshes). We keep the 7 arm joints, make the two finger
joints fixed (the hand is rigid: parts are pre-grasped), drop the DAE visuals (MuJoCo cannot load
them; the STL collision meshes double as visuals) and resolve ``package://`` mesh paths.
"""

from __future__ import annotations

import functools
import re
import sys
from pathlib import Path

_PACKAGE_PREFIX = "package://"


def _share_dirs() -> list[Path]:
    """Candidate ``share`` folders of the cmeel prefix, one per site-packages entry."""
    dirs = []
    for entry in sys.path:
        share = Path(entry) / "cmeel.prefix" / "share"
        if share.is_dir():
            dirs.append(share)
    return dirs


def find_asset(relative: str) -> Path:
    """Absolute path of a file that example-robot-data ships, e.g. the Panda URDF."""
    for share in _share_dirs():
        path = share / relative
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"{relative} not found under any cmeel.prefix/share on sys.path; "
        "install it with `pip install example-robot-data`"
    )


@functools.lru_cache(maxsize=8)
def panda_urdf(relative: str = "example-robot-data/robots/panda_description/urdf/panda.urdf") -> str:
    """URDF text of the rigid-hand Panda with absolute mesh paths and no visual elements."""
    path = find_asset(relative)
    share = str(path).split("example-robot-data/")[0]
    text = path.read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = text.replace(_PACKAGE_PREFIX, share)
    text, n_fixed = re.subn(
        r'(<joint name="panda_finger_joint\d+" )type="prismatic"', r'\1type="fixed"', text
    )
    if n_fixed != 2:
        raise RuntimeError(f"expected 2 finger joints in {path}, found {n_fixed}")
    return text
