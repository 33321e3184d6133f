"""RLPD with demonstrations and interventions (HIL-SERL) on the PAKT envs: agent, replay
buffers, success classifier, trainer and CLIs. Needs the ``rl`` install extra (torch and
TorchRL), which the env and the control server do not."""

from importlib.util import find_spec

_MISSING = [name for name in ("torch", "torchrl", "tensordict", "hydra", "safetensors", "tensorboard", "tqdm")
            if find_spec(name) is None]
if _MISSING:
    raise ImportError(f"pakt_rl needs the 'rl' extra ({', '.join(_MISSING)} not installed): "
                      "pip install 'pakt[rl]'")
