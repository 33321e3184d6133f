"""RLPD gradient steps per second on this machine (state observations, the paper's batch 256,
networks and critic-to-actor ratio 2). Usage::

    pakt-bench-agent --out results/agent --steps 200
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from tensordict import TensorDict

from pakt_env.io import atomic_write_json
from pakt_rl.agent import RLPDAgent


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/agent")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--batch-size", type=int, default=256)
    args = parser.parse_args(argv)
    g = torch.Generator().manual_seed(0)
    n = args.batch_size
    batch = TensorDict({
        "observation": torch.randn(n, 12, generator=g), "action": torch.rand(n, 6, generator=g) * 2 - 1,
        "reward": torch.zeros(n), "terminated": torch.zeros(n, dtype=torch.bool),
        ("next", "observation"): torch.randn(n, 12, generator=g),
    }, batch_size=[n])
    agent = RLPDAgent(12, 6)
    for _ in range(5):
        agent.update(lambda: batch)
    t0 = time.perf_counter()
    for _ in range(args.steps):
        agent.update(lambda: batch)
    rate = args.steps / (time.perf_counter() - t0)
    report = {"obs": "state", "batch_size": n, "gradient_steps_per_s": rate, "torch_threads": torch.get_num_threads()}
    atomic_write_json(Path(args.out) / "agent.json", report)
    print(f"{rate:.1f} gradient steps/s (state, batch {n}, {torch.get_num_threads()} threads)")
    return report


if __name__ == "__main__":
    main()
