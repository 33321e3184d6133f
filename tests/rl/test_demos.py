"""The demonstration file: safetensors, bit-identical round trip, documented metadata."""

import numpy as np
import pytest
import torch
from safetensors.numpy import load_file, save_file

from pakt_env.envs import PaktEnv
from pakt_rl.data.demo_file import decode_state
from pakt_rl.data.demos import load_demos, record_demos, save_demos


@pytest.fixture(scope="module")
def pixel_demos():
    kwargs = dict(task="peg", controller="pakt", obs_mode="pixels", image_size=32)
    env = PaktEnv(**kwargs)
    yield record_demos(env, "kinesthetic", 2, seed=0), kwargs
    env.close()


def test_demonstrations_round_trip_bit_identically(tmp_path, pixel_demos):
    demos, _ = pixel_demos
    path = save_demos(demos, tmp_path / "demos.safetensors")
    back = load_demos(path)
    assert back["episodes"] == demos["episodes"] and back["meta"] == demos["meta"]
    a, b = demos["transitions"], back["transitions"]
    assert set(a.keys(include_nested=True, leaves_only=True)) == set(b.keys(include_nested=True, leaves_only=True))
    for key in a.keys(include_nested=True, leaves_only=True):
        assert a[key].dtype == b[key].dtype and torch.equal(a[key], b[key]), key
    assert b["pixels"].shape[1:] == (2, 32, 32, 3) and b["pixels"].dtype == torch.uint8
    assert int(b["intervention"].sum()) == len(b) == sum(e["length"] for e in back["episodes"])


def test_the_file_is_plain_safetensors_and_decodes_to_the_env_state(tmp_path, pixel_demos):
    demos, kwargs = pixel_demos
    path = save_demos(demos, tmp_path / "demos.safetensors")
    arrays = load_file(str(path))  # any safetensors reader, no PAKT code
    assert arrays["action"].shape == (len(demos["transitions"]), 6) and "next.observation" in arrays
    raw = decode_state(arrays["observation"][0], demos["meta"]["encoder"])
    obs, _ = PaktEnv(**{**kwargs, "obs_mode": "state"}).reset(seed=demos["episodes"][0]["seed"])
    np.testing.assert_allclose(raw, np.concatenate([obs["tcp_pose"], obs["tcp_vel"]]), atol=1e-6)


def test_a_foreign_file_is_refused_with_its_name(tmp_path):
    other = tmp_path / "weights.safetensors"
    save_file({"w": np.zeros(3, np.float32)}, str(other))
    with pytest.raises(ValueError, match="weights.safetensors: not a pakt-demos file"):
        load_demos(other)
    (tmp_path / "junk.safetensors").write_bytes(b"not a file")
    with pytest.raises(ValueError, match="not a safetensors demonstration file"):
        load_demos(tmp_path / "junk.safetensors")
