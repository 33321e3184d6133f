"""The training loop: :mod:`~pakt_rl.training.setup` builds a run's agent, env and operator
session from its configuration; :mod:`~pakt_rl.training.trainer` learns (and acts, in sync
mode); :mod:`~pakt_rl.training.acting` acts in processes of its own (async, distributed);
:mod:`~pakt_rl.training.evaluation`, :mod:`~pakt_rl.training.checkpoints` and
:mod:`~pakt_rl.training.curves` evaluate policies, read checkpoints and plot progress."""
