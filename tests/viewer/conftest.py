"""Headless Chromium for the viewer tests: read what an exported HTML page actually draws."""

import json
import os
import re
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

# Waits until meshcat has run every command of the page (each one is its own fetch()), stops
# the animation, seeks it to each requested time and records the world matrices of the nodes.
_PROBE = """
<script>
(function () {
  const request = %s;
  function node(path) { return viewer.scene_tree.find(path.split("/")); }
  function ready() {
    if (viewer.animator.actions.length < request.n_actions) return false;
    return request.paths.every(p => node(p).children["<object>"] !== undefined);
  }
  function record() {
    viewer.animator.pause();
    const frames = [];
    for (const t of request.times) {
      viewer.animator.seek(t);
      viewer.scene_tree.object.updateMatrixWorld(true);
      const nodes = {};
      for (const p of request.paths) {
        const n = node(p);
        nodes[p] = {group: Array.from(n.object.matrixWorld.elements),
                    mesh: Array.from(n.children["<object>"].object.matrixWorld.elements)};
      }
      frames.push({time: t, nodes: nodes});
    }
    const pre = document.createElement("pre");
    pre.id = "probe";
    const root = Array.from(node(request.root).object.matrixWorld.elements);
    pre.textContent = JSON.stringify({frames: frames, root: root});
    document.body.appendChild(pre);
  }
  const poll = setInterval(function () {
    if (ready()) { clearInterval(poll); setTimeout(record, 200); }
  }, 50);
})();
</script>
"""


def run_headless(page: Path, flags: list[str], profile: Path, timeout_s: float, attempts=3):
    """Headless Chromium on ``page`` with ``flags``; its stdout (bytes).

    Headless Chromium renders these pages in about 3 s, but once in a few hundred runs it hangs
    (seen in CI: 180 s without output). A hung browser is killed with its whole process group
    (its renderer and GPU children hold the pipes) and started again with a fresh profile; the
    test fails only if every attempt hangs or the browser exits with an error.
    """
    for attempt in range(attempts):
        cmd = [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--enable-unsafe-swiftshader",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={profile}_{attempt}",
            *flags,
            page.resolve().as_uri(),
        ]
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
        )
        try:
            out, err = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            continue
        assert proc.returncode == 0, err.decode(errors="replace")[-2000:]
        return out
    pytest.fail(f"chromium hung {attempts} times ({timeout_s:g} s each) on {page.name}")


def _run_chromium(page: Path, budget_ms: int) -> str:
    """The DOM of ``page`` after ``budget_ms`` of virtual time."""
    flags = [f"--virtual-time-budget={budget_ms}", "--dump-dom"]
    out = run_headless(page, flags, page.parent / "profile_dom", timeout_s=90)
    return out.decode(errors="replace")


@pytest.fixture
def require_chromium():
    """Skip without Chromium outside CI; in CI (.ci/run installs it) its absence fails."""
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is required in CI (.ci/run installs it)")
        pytest.skip("chromium not installed (apt-get install chromium)")


@pytest.fixture
def drawn_nodes(require_chromium):
    """``drawn_nodes(html, paths, times, n_actions, root)``: what the page draws at each time.

    Returns ``{"root": 4x4, "frames": [{"time": t, "nodes": {path: {"group", "mesh"}}}]}``, the
    matrices (world, three.js y-up) of each scene path's node and of its drawn object, after
    seeking the page's animation to each time [s of playback].
    """
    import numpy as np

    def probe(html: Path, paths: list[str], times: list[float], n_actions: int, root: str):
        request = {"paths": paths, "times": times, "n_actions": n_actions, "root": root}
        page = html.with_name(html.stem + "_probe.html")
        text = html.read_text()
        assert text.count("</body>") == 1
        page.write_text(text.replace("</body>", _PROBE % json.dumps(request) + "</body>"))
        dom = _run_chromium(page, budget_ms=8000)
        m = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
        assert m is not None, "the page never finished loading its scene and animation"
        data = json.loads(m.group(1).replace("&quot;", '"'))

        def mat(e):
            return np.asarray(e, float).reshape(4, 4).T  # three.js stores column-major

        return {
            "root": mat(data["root"]),
            "frames": [
                {
                    "time": f["time"],
                    "nodes": {p: {k: mat(v) for k, v in n.items()} for p, n in f["nodes"].items()},
                }
                for f in data["frames"]
            ],
        }

    return probe


@pytest.fixture
def screenshot(require_chromium):
    """``screenshot(html, budget_ms, out)``: the RGB pixels of ``html`` after ``budget_ms``."""
    import numpy as np
    from PIL import Image

    def shot(html: Path, budget_ms: int, out: Path):
        flags = [
            "--window-size=640,480",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={out}",
        ]
        run_headless(html, flags, out.parent / f"profile{budget_ms}", timeout_s=60)
        return np.asarray(Image.open(out).convert("RGB"), dtype=int)

    return shot
