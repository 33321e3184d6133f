"""Export to a LeRobot dataset, read back with LeRobot's own loader.

LeRobot cannot be installed beside PAKT's torch pin (lerobot 0.4.4, the last release for Python
3.11, needs torch<2.11), so the round trip runs in a separate environment named by
``PAKT_LEROBOT_PYTHON`` (its python; README "Datasets" shows how to make it). Without it the
LeRobot side is skipped; the feature layout is checked here either way."""

import json
import os
import subprocess
import textwrap

import pytest

from pakt_env.envs import PaktEnv
from pakt_rl.data.demos import record_demos, save_demos
from pakt_rl.data.lerobot_export import features

LEROBOT_PYTHON = os.environ.get("PAKT_LEROBOT_PYTHON")

CHECK = textwrap.dedent("""
    import json, sys
    import numpy as np
    from pakt_rl.data.demo_file import decode_state, read_demo_file
    from pakt_rl.data.lerobot_export import export, lerobot_dataset_class
    demo_file, out, images = sys.argv[1:4]
    export(demo_file, out, images=images)
    arrays, meta, episodes = read_demo_file(demo_file)
    ds = lerobot_dataset_class()("pakt/check", root=out)
    state = decode_state(arrays["observation"], meta["encoder"])
    image_error = 0.0
    for i in range(len(ds)):
        item = ds[i]
        assert np.array_equal(item["observation.state"].numpy(), state[i]), i
        assert np.array_equal(item["action"].numpy(), arrays["action"][i]), i
        assert float(item["next.reward"]) == float(arrays["reward"][i])
        assert bool(item["next.done"]) == bool(arrays["terminated"][i] | arrays["truncated"][i])
        assert bool(item["complementary_info.is_intervention"]) == bool(arrays["intervention"][i])
        for k, cam in enumerate(("wrist_1", "wrist_2")):
            img = (item["observation.images." + cam].permute(1, 2, 0).numpy() * 255).round()  # (C,H,W) in [0, 1]
            image_error = max(image_error, float(np.abs(img - arrays["pixels"][i, k]).mean()))
    starts = [int(ds[e["start"]]["frame_index"]) for e in episodes]
    print(json.dumps({"episodes": ds.meta.total_episodes, "frames": len(ds), "fps": ds.fps, "starts": starts,
                      "episode_index": [int(ds[e["start"]]["episode_index"]) for e in episodes],
                      "image_error": image_error, "repr": repr(ds)}))
""")


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory):
    env = PaktEnv(task="peg", controller="pakt", obs_mode="pixels", image_size=32)
    demos = record_demos(env, "kinesthetic", 2)
    env.close()
    return save_demos(demos, tmp_path_factory.mktemp("demos") / "demos.safetensors"), demos


def test_feature_layout_follows_lerobot_conventions():
    f = features(64, "video")
    assert f["observation.state"]["shape"] == (12,) and f["action"]["shape"] == (6,)
    assert f["observation.images.wrist_1"] == {"dtype": "video", "shape": (64, 64, 3),
                                               "names": ["height", "width", "channels"]}
    assert {"next.reward", "next.done", "complementary_info.is_intervention"} <= set(f)
    assert not any(k.startswith("observation.images") for k in features(None, "video"))


@pytest.mark.skipif(not LEROBOT_PYTHON, reason="PAKT_LEROBOT_PYTHON (a python with LeRobot) not set")
@pytest.mark.parametrize("images", ["image", "video"])
def test_lerobot_reads_the_export_back(tmp_path, demo_file, images):
    path, demos = demo_file
    out = subprocess.run([LEROBOT_PYTHON, "-c", CHECK, str(path), str(tmp_path / "ds"), images],
                         capture_output=True, text=True, timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert out.returncode == 0, out.stderr[-3000:]
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["episodes"] == 2 and report["frames"] == len(demos["transitions"]) and report["fps"] == 10
    assert report["starts"] == [0, 0] and report["episode_index"] == [0, 1]
    if images == "image":
        assert report["image_error"] == 0.0  # PNG frames are lossless
    else:
        assert report["image_error"] < 8.0  # mean absolute error of lossy AV1 video, 0-255 scale
    print(images, report["image_error"], report["repr"])
