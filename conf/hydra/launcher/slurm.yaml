# A SLURM cluster through submitit (pip install "pakt[slurm]"): pakt-train -m hydra/launcher=slurm ...
# One task per run with as many CPUs as the run's torch threads; adjust partition and time to the cluster.
defaults:
  - submitit_slurm
cpus_per_task: ${threads}
tasks_per_node: 1
mem_gb: 8
timeout_min: 240
