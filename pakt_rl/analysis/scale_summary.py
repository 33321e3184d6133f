"""The action-scale study across tasks (issue 22): each condition's best scale on every task, in
commanded and in realized motion, the paper-shaped table at those scales, and each controller's
default scale per task by the rule fixed before the limit fixture and busbar runs
(:func:`controller_default`, :func:`defaults_decision`).

Reads each task's ``dose_response.json`` (:mod:`pakt_rl.analysis.dose_response`) and the motion
probes (:mod:`pakt_rl.analysis.motion_report`) of that task at any scale: TCP translation per
10 Hz step of a saturated action, summarized as the median of steps 2-6 (step 1 accelerates from
rest; a later step may end at the workspace box). Writes ``scale_summary.md`` and
``scale_summary.json`` (``tasks``: per task; ``decision``); a task whose planned cells (``--cells``, the study script's
``STUDY_CELLS`` syntax) are not all finished is marked incomplete. Usage::

    python -m pakt_rl.analysis.scale_summary --root results/action_scale \\
        --motion results/action_scale/*/motion_*mm.json results/diagnostics/motion/*.json \\
        --out results/action_scale
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pakt_env.errors import ConfigError, command_line
from pakt_env.io import atomic_write_json, atomic_write_text
from pakt_env.tasks import TASKS
from pakt_rl.analysis.dose_response import MIN_SUCCESS
from pakt_rl.analysis.experiment import LETTERS, fmt, paper_shaped_header, paper_shaped_rows
from pakt_rl.config import CONDITIONS, TrainConfig


def parse_cells(cells: str) -> dict[float, list[int]]:
    """``"3.5:0,1,2 6:0,1"`` -> ``{3.5: [0, 1, 2], 6.0: [0, 1]}`` (scale [mm] -> seeds)."""
    out = {}
    for cell in cells.split():
        scale, _, seeds = cell.partition(":")
        if not seeds:
            raise ConfigError(f"cell {cell!r}: expected SCALE:SEED[,SEED...], e.g. 3.5:0,1,2")
        out[float(scale)] = [int(s) for s in seeds.split(",")]
    return out


def realized_mm(motion_files: list[Path]) -> dict[tuple[str, float], dict[str, float]]:
    """``(task, commanded scale [mm]) -> condition -> realized translation [mm per step]`` (median
    of probe steps 2-6)."""
    out: dict = {}
    for path in motion_files:
        report = json.loads(path.read_text())
        for c, steps in report["probe_mm_per_step"].items():
            key = (report["task"], round(float(report["action_scale_mm"][c]), 3))
            out.setdefault(key, {})[c] = float(np.median(steps[1:6]))
    return out


def missing_cells(curves: dict, planned: dict[float, list[int]]) -> list[str]:
    """The planned ``condition scale seed`` cells without a finished run, e.g. ``"H 6 mm seed 1"``."""
    missing = []
    for c in CONDITIONS:
        for scale, seeds in planned.items():
            done = set(curves.get(c, {}).get(str(scale), {}).get("seeds", []))
            missing += [f"{LETTERS[c]} {scale:g} mm seed {s}" for s in seeds if s not in done]
    return missing


def controllers() -> dict[str, str]:
    """``condition -> controller name`` (conf/condition): the realized motion depends on it alone."""
    return {c: TrainConfig.compose(next(iter(TASKS)), [f"condition={c}", "obs=state"], out_dir="unused")
            .controller["name"] for c in CONDITIONS}


CYCLE_TIE = 0.05  # default rule: cycle times within 5 % of the fastest tie, and the smaller scale wins
#: Default rule: per-controller scales are shipped if the PAKT stack's default is below the
#: paper's scale on at least this many tasks.
TASKS_FOR_PER_CONTROLLER = 2


def controller_default(curves: dict, conditions: list[str]) -> dict | None:
    """The default scale of one controller on one task (docs/experiments/action-scale.md, "How
    the defaults will be chosen"): over the runs of every condition in ``conditions`` (those
    using the controller) at each scale all of them have, the smallest scale whose mean cycle
    time (over all those seeds) is within ``CYCLE_TIE`` of the fastest among the scales where
    every seed reached ``MIN_SUCCESS``; where no scale does, the one with the highest minimum
    success. Returns ``default_mm`` and per scale ``success_min``, ``cycle_time_s`` and
    ``seeds`` (runs pooled); None without a scale common to the conditions."""
    common = set.intersection(*(set(curves.get(c, {})) for c in conditions))
    pooled = {}
    for scale in sorted(common, key=float):
        entries = [curves[c][scale] for c in conditions]
        cycles = [e["final_cycle_time_s"] for e in entries if e["final_cycle_time_s"]]
        n = sum(v["n"] for v in cycles)
        pooled[float(scale)] = {"success_min": min(e["final_success_rate"]["min"] for e in entries),
                                "cycle_time_s": sum(v["mean"] * v["n"] for v in cycles) / n if n else None,
                                "seeds": sum(len(e["seeds"]) for e in entries)}
    if not pooled:
        return None
    reliable = {s: e["cycle_time_s"] for s, e in pooled.items()
                if e["success_min"] >= MIN_SUCCESS and e["cycle_time_s"] is not None}
    if reliable:
        fastest = min(reliable.values())
        default = min(s for s, cycle in reliable.items() if cycle <= (1 + CYCLE_TIE) * fastest)
    else:
        default = max(pooled, key=lambda s: (pooled[s]["success_min"], -s))
    return {"default_mm": default, "reliable": bool(reliable), "scales": pooled}


def defaults_decision(summary: dict) -> dict:
    """Whether the shipped configuration gets per-controller scales: the tasks where the PAKT
    stack's default lies below the paper's scale, against ``TASKS_FOR_PER_CONTROLLER``; ``final``
    only when every task of the study is complete."""
    below = [task for task, s in summary.items()
             if (d := s["defaults"].get("pakt")) and s["paper_scale_mm"] and d["default_mm"] < s["paper_scale_mm"]]
    return {"pakt_below_paper": below, "per_controller": len(below) >= TASKS_FOR_PER_CONTROLLER,
            "final": len(summary) == len(TASKS) and all(s["complete"] for s in summary.values())}


def summarize(reports: dict[str, dict], motion: dict, planned: dict[float, list[int]],
              controller: dict[str, str]) -> dict:
    """Per task: ``complete``, ``missing``, and per condition its ``controller`` (name), the best
    scale, the realized motion there, the success over seeds and the mean cycle time at it, and the
    least success of a seed at the protocol's (paper's) scale, the one scale not planned; per task
    the relative changes, the ``paper_scale_mm`` and each controller's ``defaults``
    (:func:`controller_default`)."""
    out = {}
    for task, report in reports.items():
        curves = report["curves"]
        missing = missing_cells(curves, planned)
        conditions = {}
        for c, scale in report["best_scale"].items():
            protocol = [float(s) for s in curves[c] if float(s) not in planned]
            if len(protocol) > 1:
                raise ConfigError(f"{task} {c}: several scales outside the study's cells ({protocol}); "
                                 "expected the protocol's one")
            best = curves[c][str(scale)]
            cycle = best["final_cycle_time_s"]
            conditions[c] = {
                "controller": controller[c], "best_scale_mm": scale, "seeds": best["seeds"],
                "realized_mm_per_step": motion.get((task, scale), {}).get(c),
                "success_min": best["final_success_rate"]["min"], "success_mean": best["final_success_rate"]["mean"],
                "cycle_time_s": cycle["mean"] if cycle else None,
                "paper_scale_mm": protocol[0] if protocol else None,
                "paper_scale_success_min": (curves[c][str(protocol[0])]["final_success_rate"]["min"]
                                            if protocol else None)}
        users = {name: [c for c in CONDITIONS if controller[c] == name and c in curves]
                 for name in dict.fromkeys(controller.values())}
        defaults = {name: controller_default(curves, cs) for name, cs in users.items() if cs}
        paper = {e["paper_scale_mm"] for e in conditions.values()} - {None}
        out[task] = {"complete": not missing, "missing": missing, "conditions": conditions,
                     "table": report["table"], "relative_changes": report["relative_changes"],
                     "paper_scale_mm": paper.pop() if len(paper) == 1 else None,
                     "defaults": {k: v for k, v in defaults.items() if v is not None}}
    return out


def markdown(summary: dict, decision: dict, absent: list[str] = ()) -> str:
    """The page; ``decision``: :func:`defaults_decision` of ``summary``; ``absent``: the tasks
    asked for that have no dose-response yet."""
    md = ["# The action-scale study across tasks", "",
          "Each condition at its best scale (the rule fixed before the study: every seed >= 95/100, then the "
          "smallest mean cycle time; otherwise the highest mean success), from each task's "
          "`dose_response.json`. Realized: TCP translation per 10 Hz step of a saturated action through the "
          "condition's controller at that scale (motion probe, median of steps 2-6).", "",
          "| Task | Condition | Controller | Best scale [mm] | Realized [mm/step] | Success (min / mean over seeds) | "
          "Cycle time [s] | Paper's scale [mm]: min success |", "|---|---|---|---|---|---|---|---|"]
    for task, s in summary.items():
        for c, e in s["conditions"].items():
            success = "–" if e["success_min"] is None else f"{e['success_min']:.2f} / {e['success_mean']:.2f}"
            cells = [LETTERS[c], e["controller"].upper(), fmt(e["best_scale_mm"], "{:g}"),
                     fmt(e["realized_mm_per_step"], "{:.1f}"), success, fmt(e["cycle_time_s"], "{:.2f}"),
                     f"{fmt(e['paper_scale_mm'], '{:g}')}: {fmt(e['paper_scale_success_min'], '{:.2f}')}"]
            md.append(f"| {task}{'' if s['complete'] else ' (incomplete)'} | " + " | ".join(cells) + " |")
    md += ["", "## The paper-shaped table at each condition's best scale", "", *paper_shaped_header(list(CONDITIONS))]
    for task, s in summary.items():
        md += paper_shaped_rows(task, s["table"], list(CONDITIONS), "ours" if s["complete"] else "ours, incomplete")
    columns = list(dict.fromkeys((ch["quantity"], ch["comparison"]) for s in summary.values()
                                 for ch in s["relative_changes"]))
    md += ["", "Relative changes at the best scales (ours / paper):", "",
           "| Task | " + " | ".join(f"{q}, {c}" for q, c in columns) + " |", "|---|" + "---|" * len(columns)]
    for task, s in summary.items():
        found = {(ch["quantity"], ch["comparison"]): ch for ch in s["relative_changes"]}
        md.append(f"| {task} | " + " | ".join(
            f"{fmt(found[k]['ours'], '{:+.0%}')} / {fmt(found[k]['paper'], '{:+.0%}')}" if k in found else "–"
            for k in columns) + " |")
    md += ["", "## Each controller's default scale", "",
           f"The rule fixed before the limit fixture and busbar runs: over all runs of the conditions using the "
           f"controller (C5: B; PAKT: H and P), the smallest scale within {CYCLE_TIE:.0%} of the fastest mean cycle "
           f"time among the scales where every seed reached {MIN_SUCCESS:.0%} success; otherwise the highest "
           "minimum success. Per scale: minimum success over the pooled seeds, mean cycle time [s], seeds.", "",
           "| Task | Controller | Default [mm] | Paper's scale [mm] | Per scale: min success, cycle time (seeds) |",
           "|---|---|---|---|---|"]
    for task, s in summary.items():
        for name, d in s["defaults"].items():
            scales = "; ".join(f"{k:g} mm: {e['success_min']:.2f}, {fmt(e['cycle_time_s'], '{:.2f}')} ({e['seeds']})"
                               for k, e in d["scales"].items())
            md.append(f"| {task}{'' if s['complete'] else ' (incomplete)'} | {name.upper()} | {d['default_mm']:g}"
                      f"{'' if d['reliable'] else ' (no scale reliable)'} | {fmt(s['paper_scale_mm'], '{:g}')} | "
                      f"{scales} |")
    md += ["", f"The PAKT stack's default lies below the paper's scale on {len(decision['pakt_below_paper'])} "
           f"task(s) ({', '.join(decision['pakt_below_paper']) or 'none'}); at least {TASKS_FOR_PER_CONTROLLER} "
           f"ship per-controller scales: {'yes' if decision['per_controller'] else 'no'}"
           f"{'' if decision['final'] else ' (provisional: the study is not complete)'}."]
    md += ["", "Cells not finished: " + ("; ".join(f"{task}: {', '.join(s['missing'])}" for task, s in summary.items()
                                                if s["missing"]) or "none")]
    if absent:
        md += ["", f"Tasks without a dose-response yet (no study run finished): {', '.join(absent)}"]
    md.append("")
    return "\n".join(md)


@command_line("python -m pakt_rl.analysis.scale_summary")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", required=True, type=Path, help="folder of <task>/dose_response.json")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--motion", nargs="*", default=[], type=Path, help="motion_report JSON files")
    parser.add_argument("--cells", default="3.5:0,1,2 6:0,1", help="the study's planned scale:seeds cells")
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args(argv)
    reports = {}
    for task in args.tasks:
        path = args.root / task / "dose_response.json"
        if path.is_file():
            reports[task] = json.loads(path.read_text())
    if not reports:
        parser.error(f"no <task>/dose_response.json under {args.root} for {', '.join(args.tasks)}")
    summary = summarize(reports, realized_mm(args.motion), parse_cells(args.cells), controllers())
    args.out.mkdir(parents=True, exist_ok=True)
    decision = defaults_decision(summary)
    atomic_write_json(args.out / "scale_summary.json", {"tasks": summary, "decision": decision})
    absent = [task for task in args.tasks if task not in reports]
    atomic_write_text(args.out / "scale_summary.md", markdown(summary, decision, absent))
    print(f"{len(summary)} tasks ({', '.join(t for t, s in summary.items() if s['complete']) or 'none'} complete"
          f"{'; none yet: ' + ', '.join(absent) if absent else ''}) -> {args.out / 'scale_summary.md'}")


if __name__ == "__main__":
    main()
