"""Smoke tests of the benchmark CLIs and examples with tiny settings: they run end to end and
write well-formed figures (the figures themselves are checked by the physics tests)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=ROOT):
    result = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def test_controller_benchmark_writes_json_table_and_plot(tmp_path):
    run("-m", "pakt_env.bench.controllers", "--out", str(tmp_path), "--controllers", "pakt", "c5", "--no-sweep")
    report = json.loads((tmp_path / "controller_comparison.json").read_text())
    assert set(report["tracking"]) == set(report["contact"]) == {"pakt", "c5"}
    for c in ("pakt", "c5"):
        assert len(report["tracking"][c]["mean_abs_error_mm"]) == 3
        cell = report["contact"][c]["spring"]["0.10"]
        assert cell["stops"] == 5 and cell["impact_peak_N"]["min"] > 1.0  # every phase touched and stopped
        assert cell["impact_peak_N"]["min"] <= cell["impact_peak_N"]["mean"] <= cell["impact_peak_N"]["max"]
    # The same ramp for every controller: C1's impact speed is its -z velocity limit (0.09 m/s on peg).
    assert report["contact"]["pakt"]["spring"]["0.10"]["impact_speed_m_s"]["max"] < 0.0905
    # C5 lags behind C1 (error clipping), as in the paper.
    assert report["tracking"]["c5"]["mean_abs_error_mm"][0] > report["tracking"]["pakt"]["mean_abs_error_mm"][0]
    assert "C5 (HIL-SERL)" in (tmp_path / "controller_comparison.md").read_text()
    assert (tmp_path / "controller_comparison.png").stat().st_size > 10_000


def test_timing_and_env_benchmarks_run(tmp_path):
    run("-m", "pakt_env.bench.timing", "--out", str(tmp_path), "--ticks", "2000")
    timing = json.loads((tmp_path / "timing.json").read_text())
    assert timing["ticks"] == 2000 and 0 < timing["tick_us"]["median"] < timing["tick_us"]["max"]
    run("-m", "pakt_env.bench.env_throughput", "--out", str(tmp_path), "--steps", "5", "--tasks", "peg")
    env = json.loads((tmp_path / "env_throughput.json").read_text())["peg"]
    # Rates of a 5-step run depend on the machine's load; what must hold is the bookkeeping.
    for mode in ("state", "pixel"):
        rate = env[f"{mode}_steps_per_s"]
        assert np.isfinite(rate) and rate > 0
        assert env[f"{mode}_vs_physics"] == pytest.approx(env["physics_alone_steps_per_s"] / rate)


def test_operator_benchmark_runs(tmp_path):
    run("-m", "pakt_env.bench.operators", "--out", str(tmp_path), "--episodes", "1", "--tasks", "peg")
    report = json.loads((tmp_path / "operators.json").read_text())["peg"]
    assert report["kinesthetic"]["success_rate"] == 1.0 and report["spacemouse"]["success_rate"] == 1.0


def test_operator_benchmark_task_params_reach_the_env_and_bad_keys_fail_before_any_demo(tmp_path):
    """``--task-param`` builds the nested override the env merges into conf/task: the reference
    generator the demonstrations run through has the overridden limit and keeps the others;
    a key conf/task does not have, or an item without ``=``, is a usage error naming it."""
    from pakt_env.bench.operators import task_overrides
    from pakt_env.envs import PaktEnv

    overrides = task_overrides(["reference_limits.translation_velocity=[-0.03,0.03]", "episode_length=40"])
    assert overrides == {"reference_limits": {"translation_velocity": [-0.03, 0.03]}, "episode_length": 40}
    env = PaktEnv("peg", obs_mode="state", task_params=overrides)
    limits = env.task.params.motion_limits
    np.testing.assert_allclose(limits.vel_min[:3], -0.03)
    np.testing.assert_allclose(limits.vel_max[:3], 0.03)
    np.testing.assert_allclose(limits.vel_max[3:], 0.20)  # rotation: peg's table, untouched
    assert env.task.params.episode_length == 40
    env.close()
    for bad, message in (("reference_limits.translation_speed=[-0.03,0.03]",
                          "unknown key task.reference_limits.translation_speed"),
                         ("episode_length", "expected KEY=VALUE"), ("reference_limits.=1", "expected KEY=VALUE")):
        result = subprocess.run([sys.executable, "-m", "pakt_env.bench.operators", "--out", str(tmp_path),
                                 "--tasks", "peg", "--task-param", bad], cwd=ROOT, capture_output=True,
                                text=True, timeout=120)
        assert result.returncode == 2 and message in result.stderr, (bad, result.stderr[-500:])
    assert not (tmp_path / "operators.json").exists()


@pytest.mark.parametrize("script, args", [
    ("examples/02_kinesthetic_demo.py", ["--task", "peg"]),
    ("examples/03_spacemouse_demo.py", ["--task", "peg"]),
])
def test_examples_run(tmp_path, script, args):
    extra = ["--out", str(tmp_path / "demo.npz")] if "02_" in script else []
    assert "success" in run(script, *args, *extra)


def test_random_rollout_video(tmp_path):
    pytest.importorskip("imageio")
    out = tmp_path / "random.mp4"
    run("examples/01_random_rollout_video.py", "--steps", "5", "--out", str(out))
    assert out.stat().st_size > 1000


def test_agent_benchmark_writes_its_rates(tmp_path):
    """Through the installed console script: it must exit 0 (a main that returns a value makes
    the script exit 1)."""
    script = shutil.which("pakt-bench-agent")
    assert script, "pakt-bench-agent is not installed"
    out = subprocess.run([script, "--out", str(tmp_path), "--steps", "4", "--pixel-steps", "1", "--batch-size", "8",
                          "--image-size", "32"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    report = json.loads((tmp_path / "agent.json").read_text())
    rates = report["gradient_steps_per_s"]
    assert set(rates) == {"state", "state_reference", "pixels_raw", "pixels_cached"}
    assert all(np.isfinite(v) and v > 0 for v in rates.values()) and report["encode_ms_per_image"] > 0
