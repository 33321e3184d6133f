"""The cell's live view: a loopback web page with the wrist images, the classifier, who acts,
the policy period and the latest evaluation; in headless Chromium where it is installed."""

import io
import json
import shutil
import subprocess
import urllib.error
import urllib.request

import numpy as np
import pytest

from pakt_rl.training.live_view import LiveView


def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as reply:
            return reply.status, reply.read()
    except urllib.error.HTTPError as err:
        return err.code, b""


def _frames():
    rng = np.random.default_rng(0)
    return {"wrist_1": rng.integers(0, 256, (32, 32, 3), dtype=np.uint8),
            "wrist_2": np.full((32, 32, 3), 200, np.uint8)}


def test_the_live_view_serves_the_latest_step_on_loopback():
    from PIL import Image

    view = LiveView(0, "peg", "pakt")
    try:
        assert view.url.startswith("http://127.0.0.1:")
        assert view.server.server_address[0] == "127.0.0.1"
        frames = _frames()
        view.update(frames, {"intervention": True, "reward": False, "status": "hovering"}, env_step=12, episode=3,
                    weights=40, period_s=0.1012, probability=0.31)
        view.evaluated({"success_rate": 0.8, "cycle_time_s": 1.25})
        status, body = _get(view.url + "state.json")
        state = json.loads(body)
        assert status == 200 and state["acting"] == "person" and state["classifier_probability"] == 0.31
        assert state["period_ms"] == 101.2 and state["env_step"] == 12 and state["evaluation"]["success_rate"] == 0.8
        for cam, image in frames.items():  # the images as the policy sees them, losslessly
            status, body = _get(view.url + f"{cam}.png?7")
            assert status == 200 and np.array_equal(np.asarray(Image.open(io.BytesIO(body))), image)
        view.update(frames, {"intervention": False, "reward": True}, env_step=13, episode=3, weights=40,
                    period_s=float("nan"), probability=0.97)
        state = json.loads(_get(view.url + "state.json")[1])
        assert state["acting"] == "policy" and state["reward"] and state["period_ms"] is None
        assert _get(view.url)[0] == 200 and b"PAKT cell" in _get(view.url)[1]
        assert _get(view.url + "../etc/passwd")[0] == 404 and _get(view.url + "wrist_3.png")[0] == 404
    finally:
        view.close()


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium (apt-get install chromium)")
def test_the_live_view_renders_in_headless_chromium(tmp_path):
    """The page's script fills the table and the images in a real browser: the screenshot shows
    the person acting (red text) and the wrist images."""
    from PIL import Image

    view = LiveView(0, "peg", "pakt")
    try:
        view.update(_frames(), {"intervention": True, "reward": False}, env_step=5, episode=1, weights=0,
                    period_s=0.1, probability=0.5)
        shot = tmp_path / "view.png"
        done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                               "--virtual-time-budget=3000", f"--screenshot={shot}", "--window-size=800,620",
                               view.url], capture_output=True, text=True, timeout=120)
        assert shot.exists(), done.stderr[-2000:]
        pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
        # The second wrist image (uniform 200 grey) fills a square of the page.
        grey = (np.abs(pixels - 200).max(axis=-1) == 0).sum()
        assert grey > 0.5 * 320 * 320
        red = ((pixels[..., 0] > 150) & (pixels[..., 1] < 60) & (pixels[..., 2] < 60)).sum()  # "person" in #b00
        assert red > 20
    finally:
        view.close()
