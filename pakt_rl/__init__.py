"""RLPD with demonstrations and interventions (HIL-SERL) on the PAKT envs: agent, replay
buffers, success classifier, trainer and CLIs. Training needs the ``rl`` install extra (torch,
TorchRL, Hydra; checked by :mod:`pakt_rl.extra`), which the env and the control server do not;
the demonstration file format (:mod:`pakt_rl.demo_file`) and the LeRobot exporter need none of it."""
