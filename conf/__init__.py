"""Hydra/YAML parameter files (data only), installed as ``pakt_env.conf``; see pakt_env.config."""
