"""The README's Python viewer snippet keeps its server until Ctrl-C and prints where it is."""

import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from jumpctl.viewer import JumpViewer

README = Path(__file__).resolve().parents[2] / "README.md"


def _readme_viewer_snippet() -> str:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    found = [b for b in blocks if "JumpViewer.from_result" in b]
    assert len(found) == 1, "the README has one Python viewer snippet"
    return found[0]


def _answers(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status == 200 and b"meshcat" in r.read().lower()
    except (urllib.error.URLError, ConnectionError, TimeoutError):
        return False


def _read_url(proc: subprocess.Popen, timeout_s: float = 60.0) -> str:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            pytest.fail(f"the snippet ended ({proc.returncode}): {proc.stderr.read()[-1500:]}")
        m = re.search(r"(http://\S+)", line)
        if m:
            return m.group(1)
    pytest.fail("the snippet printed no URL")


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_readme_viewer_snippet_serves_until_ctrl_c(jump_result_dir, tmp_path):
    code = _readme_viewer_snippet().replace('"runs/simulate"', repr(str(jump_result_dir)))
    assert code != _readme_viewer_snippet()
    script = tmp_path / "snippet.py"
    script.write_text(code)
    env = dict(os.environ, BROWSER="true")  # webbrowser.open runs `true`: no browser
    proc = subprocess.Popen(
        [sys.executable, "-u", str(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        url = _read_url(proc)
        time.sleep(2.0)  # long after the snippet's last line: still serving
        assert proc.poll() is None, "the snippet stopped by itself"
        assert _answers(url), f"nothing answers at {url}"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0, proc.stderr.read()[-1500:]
        assert "Traceback" not in proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    t0 = time.monotonic()
    while _answers(url) and time.monotonic() - t0 < 10:
        time.sleep(0.2)
    assert not _answers(url), "the server outlived the snippet"


def test_serve_headless_for_a_while(jump_result_dir, capsys):
    viewer, summary, arrays = JumpViewer.from_result(jump_result_dir)
    with viewer:
        viewer.play(arrays, speed=4.0)
        t0 = time.monotonic()
        viewer.serve(seconds=0.3, open=False)
        assert time.monotonic() - t0 >= 0.3
        assert viewer.web_url in capsys.readouterr().out
        assert _answers(viewer.web_url)  # serve returned; the server is the viewer's until close
    assert not _answers(viewer.web_url)
    with pytest.raises(ValueError, match="seconds"):
        viewer.serve(seconds=-1.0, open=False)
