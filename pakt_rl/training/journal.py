"""The learner's journal of the steps it received since its last checkpoint (``mode=async``).

A robot's steps are the run's most expensive data: a learner that is killed (``kill -9``, the
desktop's power) between two checkpoints would lose every step streamed since the last one. The
learner appends each step to ``<run>/journal.bin`` as it receives it (flushed to the operating
system at once: a killed process loses nothing written) and empties the journal after each
checkpoint; the next run replays it into its buffers before it acts. Records: an 8-byte
little-endian length, then the pickled step (numpy arrays and plain values; the file is the run's
own). A record torn by the kill is dropped.
"""

from __future__ import annotations

import os
import pickle
import struct
from pathlib import Path

from pakt_rl.training.actor import ActedStep, unwire, wire

HEADER = struct.Struct("<Q")


class StepJournal:
    """``path``'s journal, open for appending."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.file = self.path.open("ab")

    def append(self, step: ActedStep) -> None:
        record = pickle.dumps((wire(step.transition), tuple(step[1:])), protocol=5)
        self.file.write(HEADER.pack(len(record)) + record)
        self.file.flush()

    def clear(self) -> None:
        """Empty the journal (its steps are in a checkpoint now)."""
        self.file.truncate(0)
        self.file.seek(0)
        self.file.flush()
        os.fsync(self.file.fileno())

    def close(self) -> None:
        self.file.close()


def read_journal(path: Path) -> list[ActedStep]:
    """The complete records of a journal (none for a missing file)."""
    path = Path(path)
    if not path.exists():
        return []
    data, steps, at = path.read_bytes(), [], 0
    while at + HEADER.size <= len(data):
        (size,) = HEADER.unpack_from(data, at)
        if at + HEADER.size + size > len(data):
            break  # torn by the kill
        arrays, rest = pickle.loads(data[at + HEADER.size:at + HEADER.size + size])
        steps.append(ActedStep(unwire(arrays, 1), *rest))
        at += HEADER.size + size
    return steps
