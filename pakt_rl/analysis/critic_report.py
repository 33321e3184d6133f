"""How well each run's critic predicts the returns in its own data: over the later part of the
run's saved online buffer, the critic ensemble's mean ``Q(s, a)`` of the stored transitions
against the discounted return ``G_t = sum_k gamma^k r_{t+k}`` that actually followed in the
buffer (the run's own ``gamma``), separately for policy and intervened steps. Only steps of
episodes that ended in success or failure inside the buffer count (a truncated or unfinished
episode's return is unknown past its end). ``bias = mean(Q - G)``: an overestimating critic
has ``bias > 0``. Also the run's temperature ``alpha`` and the soft target's entropy term
``-alpha log pi(a'|s')`` averaged over the buffer's next states (negative: a narrow policy, the
soft value lies below the plain return). Usage::

    python -m pakt_rl.analysis.critic_report --runs results/experiment_full/peg \\
        --out results/diagnostics/critic_bias/peg.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pakt_env.errors import ConfigError, command_line
from pakt_env.io import atomic_write_json


def discounted_returns(reward: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                       gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Per step of a buffer in time order: the discounted return to the end of its episode,
    and whether that return is complete (its episode terminated inside the buffer; steps of
    truncated episodes and of the unfinished last one are not)."""
    returns, complete = np.zeros(len(reward)), np.zeros(len(reward), bool)
    g, known = 0.0, False
    for t in range(len(reward) - 1, -1, -1):
        if terminated[t] or truncated[t]:
            g, known = 0.0, bool(terminated[t])
        g = reward[t] + gamma * g
        returns[t], complete[t] = g, known
    return returns, complete


def critic_bias(checkpoint: str | Path, later_fraction: float = 0.5) -> dict:
    """The module docstring's figures for one run's checkpoint folder, over the last
    ``later_fraction`` of its online buffer."""
    import torch

    from pakt_rl.training.checkpoints import load_policy, saved_online_buffer

    policy, cfg = load_policy(checkpoint)
    agent = policy.agent
    if agent.cameras:
        raise ConfigError(f"{checkpoint}: the critic report reads state-observation runs only")
    online = saved_online_buffer(checkpoint)
    flat = {k: online[k].numpy().reshape(len(online), -1)[:, 0] for k in ("reward", "terminated", "truncated",
                                                                          "intervention")}
    returns, complete = discounted_returns(flat["reward"], flat["terminated"].astype(bool),
                                           flat["truncated"].astype(bool), cfg.agent.gamma)
    with torch.no_grad():
        q = agent.critic(online["observation"].float(), online["action"].float()).mean(0).numpy()
        generator_state = torch.random.get_rng_state()
        torch.manual_seed(0)
        _, log_prob = agent.actor.sample(online["next", "observation"].float())
        torch.random.set_rng_state(generator_state)
    later = np.arange(len(q)) >= int((1.0 - later_fraction) * len(q))
    intervened = flat["intervention"].astype(bool)
    splits = {}
    for name, mask in (("policy", ~intervened), ("intervened", intervened)):
        m = mask & complete & later
        splits[name] = {"steps": int(m.sum()), "q": float(q[m].mean()) if m.any() else None,
                        "return": float(returns[m].mean()) if m.any() else None,
                        "bias": float((q[m] - returns[m]).mean()) if m.any() else None}
    return {"steps": len(q), "gamma": cfg.agent.gamma, "alpha": float(agent.alpha),
            "entropy_term": float((-agent.alpha * log_prob).mean()), **splits}


@command_line("python -m pakt_rl.analysis.critic_report")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", required=True, help="a comparison's folder of <condition>_seed<seed>/ runs")
    parser.add_argument("--later-fraction", type=float, default=0.5)
    parser.add_argument("--out", required=True, help="JSON file")
    parser.add_argument("--update", action="store_true",
                        help="keep the runs --out already reports and add the others that still have their "
                             "checkpoint (a long study reports each run while its checkpoint exists)")
    args = parser.parse_args(argv)
    from pakt_rl.analysis.experiment import finished_runs

    if not 0.0 < args.later_fraction <= 1.0:
        parser.error(f"--later-fraction must be in (0, 1], got {args.later_fraction}")
    runs = finished_runs(args.runs)
    if not runs:
        raise SystemExit(f"no finished <condition>_seed<seed> runs under {args.runs}")
    table = {}
    if args.update and Path(args.out).is_file():
        known = json.loads(Path(args.out).read_text())
        if known["later_fraction"] != args.later_fraction:
            parser.error(f"{args.out} was computed with --later-fraction {known['later_fraction']}")
        table = known["table"]
    for run in runs:
        if run.name in table:
            continue
        if args.update and not (run / "checkpoint").is_dir():
            print(f"{run.name:16s} no checkpoint: not reported")
            continue
        row = table[run.name] = critic_bias(run / "checkpoint", args.later_fraction)
        cells = "  ".join(f"{k} n={c['steps']} Q {c['q']:.3f} G {c['return']:.3f} bias {c['bias']:+.3f}"
                          for k, c in ((k, row[k]) for k in ("policy", "intervened")) if c["steps"])
        print(f"{run.name:16s} alpha {row['alpha']:.4f}  entropy term {row['entropy_term']:+.4f}  {cells}")
    atomic_write_json(Path(args.out), {"runs": _portable(args.runs), "later_fraction": args.later_fraction,
                                       "table": dict(sorted(table.items()))})


def _portable(folder: str) -> str:
    """The folder relative to the working directory when it lies under it: a committed report
    names no machine's absolute paths."""
    path, here = Path(folder).resolve(), Path.cwd().resolve()
    return str(path.relative_to(here)) if path.is_relative_to(here) else folder


if __name__ == "__main__":
    main()
