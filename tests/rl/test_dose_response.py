"""The action-scale study's aggregation: runs grouped by the scale their own configuration
records, seed statistics, the best-scale rule, configuration mismatches named, critic biases
matched to their runs."""

import json

import pytest

from pakt_rl.analysis.dose_response import best_scale, collect, dose_response, main


def make_run(folder, condition, seed, scale_m, success, cycle, interventions=100, first=2000, **config):
    run = folder / f"{condition}_seed{seed}"
    run.mkdir(parents=True)
    if isinstance(scale_m, dict):  # a run's saved task section with per-controller scales
        task = {"action_scale": "per_controller", "controller_action_scale": scale_m}
    else:
        task = {"action_scale": scale_m if isinstance(scale_m, str) else [scale_m, 0.02]}
    cfg = {"task": {"name": "ram", **task, "episode_length": 150},
           "controller": {"name": "c5" if condition == "baseline" else "pakt"},
           "robot": {"policy_rate_hz": 10}, "supervisor": {"time_budget_factor": 2.0}, "num_demos": 20,
           "seed": seed, "out_dir": str(run), "progress": False, "agent": {"gamma": 0.97}, **config}
    (run / "config.json").write_text(json.dumps(cfg))
    (run / "summary.json").write_text(json.dumps({
        "env_steps": 18000, "initial_demo_time_s": 60.0, "cumulative_interventions": interventions,
        "cumulative_takeovers": interventions // 10,
        "final_eval": {"success_rate": success, "cycle_time_s": cycle, "trials": 100}}))
    rows = ["env_step,episode,success,cycle_time_s,eval_success_rate", "1000,1,1,1.0,0.5"]
    if first is not None:
        rows.append(f"{first},2,1,1.0,1.0")
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    return run


def test_runs_are_grouped_by_the_scale_in_their_config_not_their_folder(tmp_path):
    mixed = tmp_path / "mixed"  # one folder holding two scales
    make_run(mixed, "pakt", 0, 0.0035, 1.0, 0.9, interventions=300)
    make_run(mixed, "pakt", 1, 0.0035, 0.96, 1.1, interventions=500, first=None)
    make_run(mixed, "pakt", 2, 0.010, 0.40, 0.7)
    rows = collect("ram", [mixed], [])
    curve = dose_response(rows)["pakt"]
    assert sorted(curve) == [3.5, 10.0]
    assert curve[3.5]["seeds"] == [0, 1] and curve[3.5]["reached"] == 1
    assert curve[3.5]["cumulative_interventions"] == {"mean": 400.0, "min": 300.0, "max": 500.0, "n": 2}
    assert curve[3.5]["first_99_step"]["n"] == 1  # the seed that never reached 20/20 has no such step
    assert curve[10.0]["final_success_rate"]["mean"] == 0.40
    with pytest.raises(ValueError, match="is a ram run, not peg"):
        collect("peg", [mixed], [])


def test_a_runs_scale_is_its_controllers_in_a_per_controller_configuration(tmp_path):
    per_controller = {"c5": [0.004, 0.02], "pakt": [0.006, 0.02]}
    for condition in ("baseline", "pakt"):
        make_run(tmp_path / "defaults", condition, 0, per_controller, 1.0, 1.0)
    make_run(tmp_path / "defaults", "hybrid", 0, "paper", 1.0, 1.0)  # RAM's paper scale, 5 mm
    rows = {r["condition"]: r["scale_mm"] for r in collect("ram", [tmp_path / "defaults"], [])}
    assert rows == {"baseline": 4.0, "hybrid": 5.0, "pakt": 6.0}


def test_the_best_scale_is_the_fastest_where_every_seed_is_reliable():
    def entry(min_success, mean_success, cycle):
        return {"final_success_rate": {"min": min_success, "mean": mean_success},
                "final_cycle_time_s": {"mean": cycle}}

    curve = {3.5: entry(0.97, 0.99, 1.0), 6.0: entry(0.95, 0.98, 0.8), 10.0: entry(0.30, 0.77, 0.5)}
    assert best_scale(curve) == 6.0  # 10 mm is faster, but one seed failed
    unreliable = {3.5: entry(0.10, 0.60, 1.0), 10.0: entry(0.0, 0.33, 0.5)}
    assert best_scale(unreliable) == 3.5  # none reliable: the most successful
    assert best_scale({}) is None


def test_the_report_names_runs_off_protocol_and_matches_critic_biases(tmp_path):
    protocol, diagnostic = tmp_path / "protocol", tmp_path / "diagnostic"
    for seed in (0, 1):
        make_run(protocol, "baseline", seed, 0.010, 1.0, 1.7)
        make_run(protocol, "pakt", seed, 0.010, 0.5, 0.7)
    make_run(diagnostic, "pakt", 0, 0.0035, 1.0, 0.9)
    make_run(diagnostic, "pakt", 1, 0.0035, 1.0, 0.95, num_demos=10)  # not the protocol's
    bias = {"runs": str(protocol), "table": {"pakt_seed0": {"policy": {"bias": 0.5}}}}
    (tmp_path / "bias.json").write_text(json.dumps(bias))
    (diagnostic / "critic_bias.json").write_text(json.dumps(
        {"runs": str(diagnostic), "table": {"pakt_seed1": {"policy": {"bias": -0.05}}}}))
    main(["--task", "ram", "--runs", str(protocol), str(diagnostic), "--critic-bias", str(tmp_path / "bias.json"),
          "--out", str(tmp_path / "out")])
    result = json.loads((tmp_path / "out" / "dose_response.json").read_text())
    by_run = {(r["folder"], r["run"]): r for r in result["runs"]}
    assert by_run[(str(protocol), "pakt_seed0")]["critic_bias"] == 0.5
    assert by_run[(str(diagnostic), "pakt_seed1")]["critic_bias"] == -0.05
    assert by_run[(str(protocol), "pakt_seed1")]["critic_bias"] is None
    assert by_run[(str(diagnostic), "pakt_seed1")]["config_differs"] == ["num_demos"]
    assert by_run[(str(diagnostic), "pakt_seed0")]["config_differs"] == []
    assert result["best_scale"] == {"baseline": 10.0, "pakt": 3.5}
    page = (tmp_path / "out" / "dose_response.md").read_text()
    assert "| P | 1 | 3.5 | " in page and "num_demos" in page
    assert (tmp_path / "out" / "dose_response.png").stat().st_size > 10_000
