"""The paper's three-way comparison (:mod:`~pakt_rl.analysis.experiment`, ``pakt-experiment``)
and the diagnostic reports of its runs: demonstrations against the supervisor's path, where
rollouts end, critic bias, commanded vs realized motion."""
