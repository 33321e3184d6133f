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

from pakt_env.errors import MissingFileError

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
    raise MissingFileError(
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


HAND_ELEMENTS = ("joint", "panda_hand_joint"), ("link", "panda_hand"), ("link", "panda_hand_tcp"), \
    ("joint", "panda_hand_tcp_joint"), ("link", "panda_leftfinger"), ("link", "panda_rightfinger"), \
    ("joint", "panda_finger_joint1"), ("joint", "panda_finger_joint2")


@functools.lru_cache(maxsize=4)
def arm_with_franka_hand(source: str) -> str:
    """URDF text of an arm that a Python package ships, ``<package>/<path>`` (e.g. franky-sim's
    hand-less FR3, ``franky_sim/assets/fr3_clean.urdf``, ending at the flange ``link8``), with the
    Franka Hand of example-robot-data's Panda URDF mounted on its flange: the hand, its TCP
    frame and the two (fixed) fingers with their inertials, renamed ``fr3_*``. The Franka Hand
    is the same part on both arms; only the arm differs."""
    from importlib import resources

    package, _, relative = source.partition("/")
    try:
        arm = resources.files(package).joinpath(relative).read_text()
    except ModuleNotFoundError:
        raise MissingFileError(f"robot description {source!r}: package {package!r} is not installed "
                                f"(the FR3 description ships with franky-sim: pip install -e \".[fr3]\")") from None
    panda = panda_urdf()
    parts = []
    for tag, name in HAND_ELEMENTS:
        match = re.search(rf'<{tag} name="{name}"[^>]*>.*?</{tag}>', panda, flags=re.S)
        if match is None:
            raise RuntimeError(f"no {tag} {name!r} in example-robot-data's Panda URDF")
        parts.append(match.group(0))
    hand = "\n".join(parts).replace('"panda_link8"', '"link8"').replace('"panda_', '"fr3_')
    if '<link name="link8"' not in arm:
        raise RuntimeError(f"{source} has no flange link 'link8' to mount the hand on")
    return arm.replace("</robot>", hand + "\n</robot>")


def robot_urdf(source: str) -> str:
    """The URDF of ``conf/robot/<name>.yaml``'s ``urdf``: example-robot-data's Panda (a path
    under its cmeel share) or an arm a package ships with the Franka Hand added."""
    if source.startswith("example-robot-data/"):
        return panda_urdf(source)
    return arm_with_franka_hand(source)
