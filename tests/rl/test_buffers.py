"""The frame-once replay layout: every transition comes back exactly as it was added, with each
observation stored once, across episode starts, corrective subsets, interleaved actors and a
wrapped ring; and the storage it allocates is what the disk check says."""

import pytest
import torch
from tensordict import TensorDict

from pakt_rl.agent.buffers import FrameOnceBuffer, RLPDBuffers, TransitionBuffer

IMAGE = (2, 8, 8, 3)  # two small cameras


def episode(length, first_id, seed):
    """One episode's transitions; ``observation[0]`` is a unique step id, the images random."""
    g = torch.Generator().manual_seed(seed)
    ids = torch.arange(first_id, first_id + length + 1, dtype=torch.float32)
    states = torch.cat([ids[:, None], torch.randn(length + 1, 2, generator=g)], 1)
    pixels = torch.randint(0, 256, (length + 1, *IMAGE), generator=g, dtype=torch.uint8)
    return TensorDict({
        "observation": states[:-1], "pixels": pixels[:-1],
        "action": torch.rand(length, 6, generator=g) * 2 - 1,
        "reward": (torch.arange(length) == length - 1).float(),
        "terminated": torch.arange(length) == length - 1,
        "truncated": torch.zeros(length, dtype=torch.bool),
        "intervention": torch.rand(length, generator=g) > 0.5,
        "next": {"observation": states[1:], "pixels": pixels[1:]},
    }, batch_size=[length])


def episodes(lengths, seed=0):
    return [episode(n, 1000 * i, seed + i) for i, n in enumerate(lengths)]


def assert_same(a: TensorDict, b: TensorDict):
    assert set(a.keys(True, True)) == set(b.keys(True, True))
    for key in a.keys(True, True):
        assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("step_by_step", [True, False])
def test_every_transition_comes_back_as_added_and_each_observation_is_stored_once(step_by_step):
    lengths = [1, 5, 17, 3]
    data = episodes(lengths)
    buffer = FrameOnceBuffer(100, torch.Generator().manual_seed(0))
    for ep in data:
        for chunk in (ep.split(1) if step_by_step else [ep]):
            buffer.extend(chunk)
    assert len(buffer) == sum(lengths)
    assert_same(buffer[:], torch.cat(data))
    assert_same(buffer[6], data[2][0])
    # One frame per transition and one per episode start, against two per transition.
    assert buffer._len == sum(lengths) + len(lengths)


def test_corrective_subsets_and_interleaved_actors_keep_their_own_observations():
    """The demo buffer receives the corrective steps only (gaps between them), and the online
    buffer two actors' steps in turn: no frame may be shared across a gap."""
    buffers = RLPDBuffers(200, 8, torch.Generator().manual_seed(0), 0.5, frame_once=True)
    a, b = episodes([12, 12], seed=3)
    for i in range(12):
        buffers.add(a[i:i + 1])
        buffers.add(b[i:i + 1])
    online = torch.stack([s for pair in zip(a, b) for s in pair])
    assert_same(buffers.online[:], online)
    assert_same(buffers.demo[:], online[online["intervention"]])


@pytest.mark.parametrize("chunks", ["steps", "episodes", "all_at_once"])
def test_a_wrapped_ring_samples_only_whole_transitions_of_what_it_still_holds(chunks):
    """The same 52 steps added step by step, an episode per extend (14 slots into a ring of 20:
    the second extend wraps within one call) or in one extend of 56 slots (more than the ring):
    the ring ends up holding the same transitions."""
    data = episodes([13, 13, 13, 13], seed=5)
    by_id = {int(t["observation"][0]): t for ep in data for t in ep}
    buffer = FrameOnceBuffer(20, torch.Generator().manual_seed(1))
    parts = {"steps": [step for ep in data for step in ep.split(1)], "episodes": data,
             "all_at_once": [torch.cat(data)]}[chunks]
    for part in parts:
        buffer.extend(part)
    # 56 frames written into 20 slots: the last 20 frames are the last episode's 14 and the
    # previous episode's last 6, whose first (oldest) slot lost its observation.
    held = [int(t["observation"][0]) for t in buffer[:]]
    assert sorted(held) == [2008, 2009, 2010, 2011, 2012] + list(range(3000, 3013))
    batch = buffer.sample(2000)
    drawn = batch["observation"][:, 0].long().tolist()
    assert set(drawn) == set(held)  # every held transition is drawn, none other
    for i in range(0, 2000, 37):
        assert_same(batch[i], by_id[drawn[i]])
    counts = torch.bincount(torch.tensor([held.index(d) for d in drawn]), minlength=len(held)).float()
    assert counts.min() > 0.5 * counts.mean()  # uniform over the held transitions (expected 111 each)


def test_the_disk_check_counts_what_the_storage_allocates(tmp_path):
    """On disk the frame-once layout takes half of the whole-transition layout for images (the
    paper's busbar buffers: 2 cameras x 128 x 128 x 3)."""
    example = episode(1, 0, 0)[0]
    for kind in (TransitionBuffer, FrameOnceBuffer):
        buffer = kind(64, torch.Generator(), str(tmp_path / kind.layout))
        buffer.extend(episode(3, 0, 0))
        allocated = sum(f.stat().st_size for f in (tmp_path / kind.layout).rglob("*.memmap"))
        assert allocated == pytest.approx(buffer.bytes_needed(example), rel=0.02)
    big = TensorDict({"observation": torch.zeros(12), "pixels": torch.zeros(2, 128, 128, 3, dtype=torch.uint8),
                      "action": torch.zeros(6), "reward": torch.tensor(0.0), "terminated": torch.tensor(False),
                      "truncated": torch.tensor(False), "intervention": torch.tensor(False),
                      "next": {"observation": torch.zeros(12), "pixels": torch.zeros(2, 128, 128, 3,
                                                                                   dtype=torch.uint8)}})
    whole = RLPDBuffers(200_000, 256, torch.Generator(), 0.5).bytes_needed(big)
    once = RLPDBuffers(200_000, 256, torch.Generator(), 0.5, frame_once=True).bytes_needed(big)
    frame = 2 * 128 * 128 * 3
    assert whole == pytest.approx(2 * 200_000 * 2 * frame, rel=1e-3)  # 78.7 GB
    assert once == pytest.approx(2 * 200_000 * frame, rel=1e-3)  # 39.3 GB


def test_fields_that_do_not_pair_with_next_are_refused():
    bad = episode(2, 0, 0).exclude(("next", "pixels"))
    with pytest.raises(ValueError, match="observation fields"):
        FrameOnceBuffer(10, torch.Generator()).extend(bad)
