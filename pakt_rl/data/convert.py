"""Convert HIL-SERL's pretrained Flax ResNet-10 (``resnet10_params.pkl``, ImageNet) into a
state dict of :class:`pakt_rl.agent.encoders.ResNet10` saved as ``.safetensors``. Usage::

    pakt-convert-resnet10 ~/.serl/resnet10_params.pkl --out resnet10.safetensors
    pakt-train +task=peg agent.encoder_weights=resnet10.safetensors

The pickle is HIL-SERL's parameter tree of its ``ResNetEncoder`` (``conv_init``, ``norm_init``,
``ResNetBlock_0`` .. ``ResNetBlock_3`` with ``Conv_0/1``, ``MyGroupNorm_0/1``, ``conv_proj``,
``norm_proj``), optionally under a top-level ``params``. Flax convolution kernels are
(kh, kw, in, out) and become PyTorch's (out, in, kh, kw); GroupNorm ``scale``/``bias`` become
``weight``/``bias``. Unpickling a file saved with JAX arrays needs ``jax`` installed; the
converted file does not. The file is a download (no network at run time here): fetch it once
from HIL-SERL's release page.
"""

from __future__ import annotations

import argparse
import pickle
from pathlib import Path

import numpy as np
import safetensors.torch
import torch

from pakt_env.errors import ConfigError, MissingFileError, command_line
from pakt_env.io import atomic_write_bytes
from pakt_rl.agent.encoders import ResNet10

N_BLOCKS = 4


def flax_to_torch_names() -> dict[tuple[str, ...], str]:
    """Flax parameter path -> ResNet10 state-dict key."""
    names = {("conv_init", "kernel"): "stem.0.weight",
             ("norm_init", "scale"): "stem.1.weight", ("norm_init", "bias"): "stem.1.bias"}
    for i in range(N_BLOCKS):
        block = f"ResNetBlock_{i}"
        for flax_conv, flax_norm, ours in (("Conv_0", "MyGroupNorm_0", "1"), ("Conv_1", "MyGroupNorm_1", "2")):
            names[(block, flax_conv, "kernel")] = f"blocks.{i}.conv{ours}.weight"
            names[(block, flax_norm, "scale")] = f"blocks.{i}.norm{ours}.weight"
            names[(block, flax_norm, "bias")] = f"blocks.{i}.norm{ours}.bias"
        if i > 0:  # stride-2 stages project the residual
            names[(block, "conv_proj", "kernel")] = f"blocks.{i}.proj.0.weight"
            names[(block, "norm_proj", "scale")] = f"blocks.{i}.proj.1.weight"
            names[(block, "norm_proj", "bias")] = f"blocks.{i}.proj.1.bias"
    return names


def _flatten(tree: dict, prefix: tuple = ()) -> dict[tuple[str, ...], np.ndarray]:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) or hasattr(value, "items"):
            out.update(_flatten(dict(value.items()), prefix + (str(key),)))
        else:
            out[prefix + (str(key),)] = np.asarray(value)
    return out


def convert_flax_params(params: dict) -> dict[str, torch.Tensor]:
    """ResNet10 state dict from a HIL-SERL Flax parameter tree; every parameter must map."""
    if "params" in params and "conv_init" not in params:
        params = params["params"]
    flat = _flatten(params)
    names = flax_to_torch_names()
    missing = sorted("/".join(k) for k in names if k not in flat)
    unexpected = sorted("/".join(k) for k in flat if k not in names)
    if missing or unexpected:
        raise ConfigError(f"not a HIL-SERL ResNet-10 parameter tree: missing {missing[:4]}, "
                          f"unexpected {unexpected[:4]}")
    reference = ResNet10().state_dict()
    state = {}
    for flax_key, ours in names.items():
        value = flat[flax_key].astype(np.float32)
        if value.ndim == 4:  # (kh, kw, in, out) -> (out, in, kh, kw)
            value = value.transpose(3, 2, 0, 1)
        if tuple(value.shape) != tuple(reference[ours].shape):
            raise ConfigError(f"{'/'.join(flax_key)}: shape {value.shape} does not fit "
                             f"{ours} {tuple(reference[ours].shape)}")
        state[ours] = torch.from_numpy(np.ascontiguousarray(value))
    return state


@command_line("pakt-convert-resnet10")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pickle", type=Path, help="HIL-SERL resnet10_params.pkl")
    parser.add_argument("--out", type=Path, default=Path("resnet10.safetensors"))
    args = parser.parse_args(argv)
    if not args.pickle.exists():
        raise MissingFileError(f"{args.pickle} not found")
    with args.pickle.open("rb") as f:
        try:
            params = pickle.load(f)
        except ModuleNotFoundError as e:
            raise ConfigError(f"{args.pickle} holds {e.name} objects: pip install jax to unpickle it") from None
    state = convert_flax_params(params)
    ResNet10().load_state_dict(state)  # strict: every key fits
    atomic_write_bytes(args.out, safetensors.torch.save(state))
    print(f"{len(state)} tensors ({sum(v.numel() for v in state.values()) / 1e6:.2f} M parameters) -> {args.out}")


if __name__ == "__main__":
    main()
