"""Demo and online replay buffers (TorchRL) and RLPD's 50/50 batch mixing.

A transition is a TensorDict with ``observation``, ``action`` (normalized, body frame, the
``intervene_action`` when a human acted), ``reward``, ``terminated`` (success), ``truncated``
(timeout; never stops the bootstrap), ``intervention`` and ``("next", "observation")``.
Interventions go into both buffers (paper); everything goes into the online buffer. Images,
when present, are stored as uint8. Storage lives in memory, or on disk as numpy memmaps
(``scratch_dir``) when it is large. Sampling draws from the trainer's seeded generator.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler

from pakt_env.io import atomic_write_json


def make_buffer(capacity: int, generator: torch.Generator, scratch_dir: str | None = None) -> ReplayBuffer:
    """Uniform replay buffer of ``capacity`` transitions (memmap-backed if ``scratch_dir``)."""
    storage = (LazyMemmapStorage(capacity, scratch_dir=scratch_dir, existsok=True) if scratch_dir
               else LazyTensorStorage(capacity))
    return ReplayBuffer(storage=storage, sampler=RandomSampler(), generator=generator)


class RLPDBuffers:
    """The two RLPD buffers and the mixed batch: ``demo_fraction`` of every batch from the
    demo buffer, the rest from the online buffer (128 + 128 of 256 in the paper)."""

    def __init__(self, capacity: int, batch_size: int, generator: torch.Generator,
                 demo_fraction: float, scratch_dir: str | None = None):
        if not 0.0 < demo_fraction < 1.0:
            raise ValueError(f"demo_fraction must be in (0, 1), got {demo_fraction}")
        self.batch_size, self.capacity = batch_size, capacity
        self.n_demo = int(round(batch_size * demo_fraction))
        self.n_online = batch_size - self.n_demo
        sub = (lambda name: str(Path(scratch_dir) / name)) if scratch_dir else (lambda name: None)
        self.demo = make_buffer(capacity, generator, sub("demo"))
        self.online = make_buffer(capacity, generator, sub("online"))

    def add_demo(self, transitions: TensorDict) -> None:
        self.demo.extend(transitions)

    def add(self, transitions: TensorDict) -> None:
        """Online transitions; those with ``intervention`` also go to the demo buffer."""
        self.online.extend(transitions)
        corrective = transitions["intervention"]
        if corrective.any():
            self.demo.extend(transitions[corrective])

    def sample(self) -> TensorDict:
        """A mixed batch: ``n_demo`` demo and ``n_online`` online transitions, tagged with
        ``from_demo``."""
        demo = self.demo.sample(self.n_demo)
        online = self.online.sample(self.n_online)
        batch = torch.cat([demo, online])
        batch["from_demo"] = torch.cat([torch.ones(self.n_demo, dtype=torch.bool),
                                        torch.zeros(self.n_online, dtype=torch.bool)])
        return batch

    def save(self, path: str | os.PathLike) -> None:
        """Write the filled part of both buffers (not their whole capacity) and their write
        cursors into the new folder ``path`` (TensorDict memmap layout: ``meta.json`` and one
        raw ``.memmap`` file per field, no pickle; ``<name>.json`` holds length and cursor).
        Callers make it atomic by writing into a temporary folder (the trainer's checkpoint)."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=False)
        for name, buffer in (("demo", self.demo), ("online", self.online)):
            n = len(buffer)
            if n:
                buffer.storage[:n].memmap(path / name, copy_existing=True)  # storage order
            atomic_write_json(path / f"{name}.json", {"len": n, "writer": buffer.writer.state_dict()})

    def bytes_needed(self, example: TensorDict) -> int:
        """Storage of both buffers at full capacity [bytes] for transitions like ``example``
        (one stored transition, no batch dimension)."""
        per = sum(v.element_size() * v.numel() for v in example.values(include_nested=True, leaves_only=True))
        return 2 * self.capacity * per

    def load(self, path: str | os.PathLike) -> None:
        """Replace both buffers' contents by :meth:`save`'s (storage slots and cursors as they were)."""
        path = Path(path)
        for name, buffer in (("demo", self.demo), ("online", self.online)):
            meta = json.loads((path / f"{name}.json").read_text())
            buffer.empty()
            if meta["len"]:
                buffer.extend(TensorDict.load_memmap(path / name))
            buffer.writer.load_state_dict(meta["writer"])
