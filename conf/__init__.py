"""Hydra/YAML parameter files (data only); see pakt_env.config.load_config."""
