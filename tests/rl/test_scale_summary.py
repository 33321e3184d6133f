"""The study's summary across tasks: best scales read from each task's dose-response, realized
motion matched by task and scale, unfinished planned cells named."""

import json

import pytest

from pakt_rl.analysis import dose_response, scale_summary
from tests.rl.test_dose_response import make_run


def write_motion(path, task, scale_mm, c5_steps, pakt_steps):
    conditions = ("baseline", "hybrid", "pakt")
    path.write_text(json.dumps({"task": task, "action_scale_mm": dict.fromkeys(conditions, scale_mm),
                                "probe_mm_per_step": dict(zip(conditions, (c5_steps, pakt_steps, pakt_steps)))}))
    return path


def test_the_summary_reads_best_scales_realized_motion_and_names_missing_cells(tmp_path):
    protocol, study = tmp_path / "protocol", tmp_path / "study"
    for seed in (0, 1):
        make_run(protocol, "baseline", seed, 0.005, 1.0, 1.8)
        make_run(protocol, "hybrid", seed, 0.005, 1.0, 0.8)
        make_run(protocol, "pakt", seed, 0.005, 1.0 if seed else 0.4, 0.7)  # one failed seed at 5 mm
        make_run(study, "pakt", seed, 0.0035, 1.0, 0.9)
    make_run(study, "baseline", 0, 0.0035, 1.0, 2.5)  # baseline seed 1 and hybrid at 3.5 mm missing
    dose_response.main(["--task", "ram", "--runs", str(protocol), str(study), "--out", str(tmp_path / "ram")])
    motion = [write_motion(tmp_path / "m35.json", "ram", 3.5, [0.5, 1.1, 1.2, 1.3, 1.2, 1.2],
                           [2, 3.6, 3.5, 3.7, 3.6, 0.4]),  # the last step cut by the box
              write_motion(tmp_path / "m5.json", "ram", 5.0, [0.7, 1.6, 1.7, 1.7, 1.6, 1.7],
                           [3, 4.6, 4.5, 4.6, 4.6, 4.6])]
    scale_summary.main(["--root", str(tmp_path), "--tasks", "ram", "busbar", "--motion", *map(str, motion),
                        "--cells", "3.5:0,1", "--out", str(tmp_path / "out")])
    summary = json.loads((tmp_path / "out" / "scale_summary.json").read_text())["tasks"]["ram"]
    assert not summary["complete"]
    assert summary["missing"] == ["B 3.5 mm seed 1", "H 3.5 mm seed 0", "H 3.5 mm seed 1"]
    pakt = summary["conditions"]["pakt"]
    assert pakt["best_scale_mm"] == 3.5  # the only scale where every seed reached 95/100
    assert pakt["realized_mm_per_step"] == pytest.approx(3.6)  # median of steps 2-6: the box-cut 0.4 aside
    assert pakt["paper_scale_mm"] == 5.0 and pakt["paper_scale_success_min"] == pytest.approx(0.4)
    baseline = summary["conditions"]["baseline"]
    assert baseline["best_scale_mm"] == 5.0 and baseline["realized_mm_per_step"] == pytest.approx(1.7)
    page = (tmp_path / "out" / "scale_summary.md").read_text()
    assert "| ram (incomplete) | P | PAKT | 3.5 | 3.6 | 1.00 / 1.00 | 0.90 | 5: 0.40 |" in page
    assert "Tasks without a dose-response yet (no study run finished): busbar" in page  # asked for, no runs


def test_cells_are_parsed_as_the_study_script_writes_them():
    assert scale_summary.parse_cells("3.5:0,1,2 6:0,1") == {3.5: [0, 1, 2], 6.0: [0, 1]}
    with pytest.raises(ValueError, match="expected SCALE:SEED"):
        scale_summary.parse_cells("3.5")


def curve_entry(success_min, cycle, seeds):
    return {"seeds": list(range(seeds)), "final_success_rate": {"min": success_min},
            "final_cycle_time_s": {"mean": cycle, "n": seeds}}


def test_a_controllers_default_pools_its_conditions_and_ties_go_to_the_smaller_scale():
    curves = {"hybrid": {"3.5": curve_entry(1.0, 1.20, 3), "6.0": curve_entry(1.0, 0.80, 2),
                         "10.0": curve_entry(0.03, 1.0, 5)},
              "pakt": {"3.5": curve_entry(1.0, 1.22, 3), "6.0": curve_entry(0.96, 0.84, 2),
                       "10.0": curve_entry(1.0, 0.64, 5)}}
    default = scale_summary.controller_default(curves, ["hybrid", "pakt"])
    assert default["scales"][6.0]["cycle_time_s"] == pytest.approx(0.82)  # mean over the 4 pooled seeds
    assert default["scales"][10.0]["success_min"] == pytest.approx(0.03)  # one failed seed rules 10 mm out
    assert default["default_mm"] == 6.0
    curves["hybrid"]["3.5"] = curve_entry(1.0, 0.84, 3)  # 3.5 mm now within 5 % of 6 mm's 0.82 s
    curves["pakt"]["3.5"] = curve_entry(1.0, 0.86, 3)
    assert scale_summary.controller_default(curves, ["hybrid", "pakt"])["default_mm"] == 3.5
    curves["pakt"]["3.5"] = curve_entry(1.0, 0.90, 3)  # pooled 0.87 s: 6 % slower, 6 mm again
    assert scale_summary.controller_default(curves, ["hybrid", "pakt"])["default_mm"] == 6.0
    failing = {"baseline": {"3.5": curve_entry(0.5, 2.0, 3), "10.0": curve_entry(0.7, 1.0, 3)}}
    default = scale_summary.controller_default(failing, ["baseline"])
    assert default["default_mm"] == 10.0 and not default["reliable"]  # the highest minimum success


def test_per_controller_scales_are_shipped_when_the_pakt_default_is_below_the_papers_on_two_tasks():
    def task(pakt_mm, complete=True):
        return {"complete": complete, "paper_scale_mm": 10.0,
                "defaults": {"c5": {"default_mm": 10.0}, "pakt": {"default_mm": pakt_mm}}}
    decision = scale_summary.defaults_decision({"peg": task(6.0), "ram": task(10.0),
                                                "limit_fixture": task(10.0), "busbar": task(3.5, complete=False)})
    assert decision == {"pakt_below_paper": ["peg", "busbar"], "per_controller": True, "final": False}
    assert not scale_summary.defaults_decision({"peg": task(6.0), "ram": task(10.0)})["per_controller"]
