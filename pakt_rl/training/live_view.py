"""A live view of the cell for the person at the robot: a local web page (``live_view=PORT``,
served by the acting side on 127.0.0.1 only) with the two wrist images as the policy sees them,
the classifier's probability and verdict, who acts (policy or person), the policy period, the
weights' gradient step and the latest evaluation; on a simulated cell also the truth.

``GET /`` the page (it polls the rest every 250 ms), ``GET /state.json`` the latest step's
figures, ``GET /wrist_1.png`` and ``/wrist_2.png`` the latest images. Every other request gets a
404; the server never blocks the acting loop (the acting side only swaps in a snapshot).
"""

from __future__ import annotations

import io
import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np

from pakt_env.envs.pakt_env import CAMERAS

PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>PAKT cell</title>
<style>
 body { font-family: sans-serif; margin: 16px; background: #f6f6f6; }
 .cams img { width: 320px; height: 320px; image-rendering: pixelated; border: 1px solid #999; margin-right: 8px; }
 table { border-collapse: collapse; margin-top: 12px; }
 td { padding: 3px 12px 3px 0; }
 .person { color: #b00; font-weight: bold; } .policy { color: #070; font-weight: bold; }
 .yes { color: #070; font-weight: bold; } .no { color: #555; }
</style></head>
<body>
<h2>PAKT cell &mdash; <span id="task"></span></h2>
<div class="cams"><img id="wrist_1" alt="wrist_1"><img id="wrist_2" alt="wrist_2"></div>
<table>
 <tr><td>acting</td><td id="acting"></td></tr>
 <tr><td>classifier</td><td id="classifier"></td></tr>
 <tr><td>truth (simulated cell)</td><td id="truth"></td></tr>
 <tr><td>policy period</td><td id="period"></td></tr>
 <tr><td>env step / episode</td><td id="step"></td></tr>
 <tr><td>weights (gradient step)</td><td id="weights"></td></tr>
 <tr><td>latest evaluation</td><td id="evaluation"></td></tr>
</table>
<script>
async function refresh() {
  try {
    const s = await (await fetch('state.json', {cache: 'no-store'})).json();
    document.getElementById('task').textContent = s.task + ' (' + s.condition + ')';
    const a = document.getElementById('acting');
    a.textContent = s.acting; a.className = s.acting;
    const c = document.getElementById('classifier');
    c.textContent = s.classifier_probability === null ? 'none (ground-truth reward)'
      : 'p = ' + s.classifier_probability.toFixed(3) + (s.reward ? '  success' : '  not yet');
    c.className = s.reward ? 'yes' : 'no';
    document.getElementById('truth').textContent = s.truth === null ? '-' : s.truth;
    document.getElementById('period').textContent = s.period_ms === null ? '-' : s.period_ms.toFixed(1) + ' ms';
    document.getElementById('step').textContent = s.env_step + ' / ' + s.episode;
    document.getElementById('weights').textContent = s.weights;
    const e = s.evaluation;
    const cycle = e === null || e.cycle_time_s === null ? '' : ', cycle ' + e.cycle_time_s.toFixed(2) + ' s';
    document.getElementById('evaluation').textContent = e === null ? 'none yet'
      : 'success ' + e.success_rate.toFixed(2) + cycle;
    for (const cam of ['wrist_1', 'wrist_2'])
      if (s.images) document.getElementById(cam).src = cam + '.png?' + s.frame;
  } catch (err) { document.getElementById('acting').textContent = 'no connection'; }
}
setInterval(refresh, 250); refresh();
</script></body></html>
"""


def png(image: np.ndarray) -> bytes:
    """(H, W, 3) uint8 -> PNG bytes (Pillow, which matplotlib brings)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


class LiveView:
    """Serves the page on ``127.0.0.1:port`` (0: a free port; :attr:`url` says which) for a
    run of ``task`` in ``condition``; :meth:`update` with each step."""

    def __init__(self, port: int, task: str, condition: str):
        self.lock = threading.Lock()
        self.state = {"task": task, "condition": condition, "acting": "policy", "classifier_probability": None,
                      "reward": False, "truth": None, "period_ms": None, "env_step": 0, "episode": 0, "weights": 0,
                      "evaluation": None, "images": False, "frame": 0}
        self.images: dict[str, bytes] = {}
        view = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 (http.server's name)
                path = self.path.split("?", 1)[0]
                with view.lock:
                    if path in ("/", "/index.html"):
                        body, kind = PAGE.encode(), "text/html; charset=utf-8"
                    elif path == "/state.json":
                        body, kind = json.dumps(view.state).encode(), "application/json"
                    elif path.lstrip("/").removesuffix(".png") in view.images:
                        body, kind = view.images[path.lstrip("/").removesuffix(".png")], "image/png"
                    else:
                        body, kind = None, None
                if body is None:
                    self.send_error(HTTPStatus.NOT_FOUND, "the live view serves /, /state.json and /wrist_*.png")
                    return
                self.send_response(HTTPStatus.OK)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format, *args):  # quiet: the acting loop's log is the run's
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/"
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.2},
                                       name="pakt-live-view", daemon=True)
        self.thread.start()

    def update(self, obs: dict, info: dict, *, env_step: int, episode: int, weights: int, period_s: float,
               probability: float | None) -> None:
        """The latest step: its observation dict (wrist images when the env renders them), its
        info (``intervention``, ``success``, the reward's verdict in ``reward``), counters."""
        images = {cam: png(obs[cam]) for cam in CAMERAS if cam in obs}
        with self.lock:
            self.images.update(images)
            self.state.update(acting="person" if info.get("intervention") else "policy",
                              classifier_probability=probability, reward=bool(info.get("reward", False)),
                              truth=info.get("status"), env_step=env_step, episode=episode, weights=weights,
                              period_ms=None if not np.isfinite(period_s) else round(1e3 * period_s, 2),
                              images=bool(self.images), frame=self.state["frame"] + 1)

    def evaluated(self, result: dict) -> None:
        with self.lock:
            self.state["evaluation"] = {"success_rate": result["success_rate"], "cycle_time_s": result["cycle_time_s"]}

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
