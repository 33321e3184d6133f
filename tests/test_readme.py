"""The README's Python quick start runs as written and does what its comments say."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_quick_start_runs_and_guide_mode_moves_the_robot_along_the_pushed_wrench():
    blocks = python_blocks()
    assert len(blocks) >= 2, "the README's quick start lost its Python examples"
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 (the README's own code)
    info = namespace["info"]
    guide = namespace["guide"]
    assert info["intervention"], "an engaged GuideMode step must report an intervention"
    after = namespace["obs"]["tcp_pose"][2]
    moved_to = guide.unwrapped.state.ctrl_p.copy()  # the controller's TCP, as the stored action measures it
    start, _ = guide.reset(seed=0)
    # -5 N along world z at the TCP: the admittance moves the robot down, and the stored action
    # (a body-frame delta normalized by the action scale) is that motion: its length, scaled,
    # is the distance the TCP moved (a norm: the frame does not matter).
    assert after < start["tcp_pose"][2] - 1e-4
    moved = np.linalg.norm(moved_to - guide.unwrapped.state.ctrl_p)
    stored = np.linalg.norm(info["intervene_action"][:3] * guide.unwrapped.action_scale[:3])
    assert stored == pytest.approx(moved, abs=1e-6)


@pytest.mark.parametrize("link", re.findall(r"\]\(([^)#]+)", README.read_text()) if README.exists() else [])
def test_readme_links_point_at_files_of_the_repository(link):
    if link.startswith("http"):
        pytest.skip("external link")
    assert (README.parent / link).exists(), f"README links to {link}, which does not exist"
