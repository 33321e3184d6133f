"""One seed tree per run: every random draw of a run comes from a ``numpy.random.SeedSequence``
of the run's ``seed``, branched by purpose and then by index, so that no two purposes share a
draw (with seed 0, demonstration attempt k and training episode k used to start from the same
reset). The purposes, and what each seeds:

* ``demonstrations``: the demonstrating operator's noise, and (attempt k) the reset of each
  demonstration attempt;
* ``training`` (acting process a, episode k): the reset of each training episode;
* ``evaluation`` (env step s): the first reset of the evaluation due at step s (its rollout i
  starts from that seed + i, as every evaluation's rollouts do);
* ``final_evaluation``: the first reset of the run's final evaluation, which ``pakt-eval``
  reproduces by default;
* ``operator`` (acting process a): the simulated operator's and supervisor's noise;
* ``agent``: the networks' initialization and the replay sampling (torch);
* ``classifier`` (episode k): the classifier's scripted rollouts and placed states.

Changing the tree changes every run; runs before it (session 32) drew from scattered literals.
"""

from __future__ import annotations

import numpy as np

PURPOSES = ("demonstrations", "training", "evaluation", "final_evaluation", "operator", "agent", "classifier")


def run_seed(seed: int, purpose: str, *index: int) -> int:
    """The seed (a non-negative 31-bit integer, what ``env.reset(seed=)`` and torch take) of
    ``purpose`` and ``index`` in the tree of the run seed ``seed``."""
    if purpose not in PURPOSES:
        raise ValueError(f"unknown seed purpose {purpose!r}; valid: {', '.join(PURPOSES)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"a run seed is a non-negative integer, got {seed!r}")
    sequence = np.random.SeedSequence(int(seed), spawn_key=(PURPOSES.index(purpose), *map(int, index)))
    return int(sequence.generate_state(1, dtype=np.uint32)[0] >> 1)
