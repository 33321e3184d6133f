"""The demonstration report measures distances from the supervisor's path and action sizes."""

import numpy as np
import pytest

from pakt_env.operators.intervention import InterventionMonitor
from pakt_env.tasks import get_task
from pakt_rl.analysis.demo_report import main, statistics
from pakt_rl.data.demo_file import write_demo_file

CENTER = np.array([0.5, 0.0, 0.1, 0.0, 0.0, 0.0])


def _write(path, episodes_positions, episodes_actions):
    """A state demo file whose observations hold the given TCP positions (identity scale)."""
    obs, nxt, act, episodes = [], [], [], []
    for k, (P, A) in enumerate(zip(episodes_positions, episodes_actions)):
        state = np.zeros((len(P), 12))
        state[:, :3] = P
        state[:, :6] -= CENTER
        obs.append(state[:-1])
        nxt.append(state[1:])
        act.append(A)
        episodes.append({"start": sum(len(a) for a in act[:-1]), "length": len(A), "success": True, "seed": k,
                         "demo_time_s": 0.1 * len(A)})
    n = sum(len(a) for a in act)
    arrays = {"observation": np.vstack(obs).astype(np.float32), "next.observation": np.vstack(nxt).astype(np.float32),
              "action": np.vstack(act).astype(np.float32), "reward": np.zeros(n, np.float32),
              "intervention": np.ones(n, bool), "terminated": np.zeros(n, bool), "truncated": np.zeros(n, bool)}
    meta = {"task": "peg", "obs": "state", "encoder": {"center": CENTER.tolist(), "scale": [1.0] * 12}}
    write_demo_file(path, arrays, meta, episodes)


def test_distances_from_the_path_and_action_sizes(tmp_path):
    monitor = InterventionMonitor(get_task("peg"))
    monitor.reset(np.zeros(3))
    hover = monitor.path.hover_p.copy()  # straight above the goal
    start = hover + [0.0, 0.0, 0.04]  # straight above the hover point: the path is vertical
    on_path = np.linspace(start, hover, 11)
    beside = on_path + [0.006, 0.0, 0.0]  # 6 mm to the side after the start
    beside[0] = start
    _write(tmp_path / "baseline_seed0" / "demos.safetensors", [on_path, beside],
           [np.tile([0.0, 0.0, 0.5, 0.0, 0.0, 0.0], (10, 1)), np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (10, 1))])
    s = statistics([tmp_path / "baseline_seed0" / "demos.safetensors"], monitor)
    assert s["demonstrations"] == 2 and s["mean_length_steps"] == 10
    assert s["off_path_max_mm_mean"] == pytest.approx(3.0, abs=1e-3)  # (0 + 6) / 2 mm
    assert s["steps_beyond_half_corridor"] == 0.0  # 6 mm < 7.5 mm
    assert s["translation_action_norm_mean"] == pytest.approx(0.75)
    assert s["saturated_steps"] == pytest.approx(0.5)

    main(["--task", "peg", "--runs", str(tmp_path), "--out", str(tmp_path / "out")])
    assert (tmp_path / "out" / "peg.json").is_file()
    with pytest.raises(SystemExit, match="no <condition>_seed"):
        main(["--task", "peg", "--runs", str(tmp_path / "out")])
