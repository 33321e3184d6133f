# Parallel runs on this machine (pip install "pakt[sweep]"): pakt-train -m hydra/launcher=local ...
# n_jobs x threads must not exceed the cores (pakt-train checks it); 2 cores: 2 runs of 1 thread.
defaults:
  - joblib
n_jobs: 2                   # runs in parallel (processes)
