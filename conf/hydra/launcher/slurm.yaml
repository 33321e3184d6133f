# A SLURM cluster through submitit (pip install "pakt[slurm]"): pakt-train -m hydra/launcher=slurm ...
# One task per run with as many CPUs as the run's torch threads; adjust partition and time to the cluster.
defaults:
  - submitit_slurm
cpus_per_task: ${threads}   # CPUs per run: the run's torch threads
tasks_per_node: 1           # one run per SLURM task
mem_gb: 8                   # memory per run [GB] (state runs; pixel runs need more)
timeout_min: 240            # wall-clock limit per run [min]
