"""Flags that cannot mean what was written, per command: exit 2, the flag named, nothing written."""

import subprocess
import sys
import textwrap

import pytest

from jumpctl.cli import main

CLI = [sys.executable, "-c", "import sys; from jumpctl.cli import main; sys.exit(main())"]

BAD = [  # (arguments, text the message must contain)
    (["sweep", "--workers", "-3"], "--workers"),
    (["sweep", "--cohort", "0"], "--cohort"),
    (["sweep", "--cohort", "3", "--mass-kg", "80"], "--cohort"),
    (["sweep", "--n-k", "2"], "--n-k"),
    (["sweep", "--k-min", "5e6", "--k-max", "1e5"], "--k-min"),
    (["sweep", "--t-min", "0.8", "--t-max", "0.6"], "--t-min"),
    (["sweep", "--executor", "nomodule"], "--executor"),
    (["synth-session", "--seed", "-1"], "--seed"),
    (["simulate-human", "--no-link", "--activation-time", "0.6"], "--no-link"),
    (["solve", "--layouts", ","], "--layouts"),
    (["solve", "--layouts", "flat,foo"], "--layouts"),
    (["solve", "--no-link", "--layouts", "toe"], "--layouts"),
    (["solve", "--stiffness", "1e6"], "--stiffness"),
    (["solve", "--no-link", "--stiffness", "5000"], "--no-link"),
    (["solve", "--nodes", "0"], "--nodes"),
    (["solve", "--free-squat", "90", "40"], "--free-squat"),
    (["solve", "--no-ankle-motor", "--ankle-torque-limit", "3"], "--ankle-torque-limit"),
    (["solve", "--cop-margin", "0.2"], "--cop-margin"),
    (["solve", "--trunk-range", "30", "10"], "--trunk-range"),
    (["solve", "--max-angular-momentum", "-1"], "--max-angular-momentum"),
    (["solve", "--flight", "sideways"], "--flight"),
    (["solve", "--time-scales", "1.0,-0.8"], "--time-scales"),
    (["solve", "--time-scales", ","], "--time-scales"),
    (["solve", "--time-scales", "1,1"], "--time-scales"),
    (["solve", "--stiffness-guesses", "2e3,abc"], "--stiffness-guesses"),
    (["solve", "--no-link", "--stiffness-guesses", "2e3"], "--stiffness-guesses"),
    (["land", "--impact-duration", "0"], "--impact-duration"),
    (["land", "--lead-time", "-1"], "--lead-time"),
]


@pytest.mark.parametrize("argv, flag", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_flag_exits_2_naming_it_and_writes_nothing(tmp_path, capsys, argv, flag):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and flag in err and "Traceback" not in err, err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_view_flags_are_checked_before_the_server_starts(tmp_path, capsys):
    missing = tmp_path / "nothing"
    for extra, flag in (
        (["--serve-seconds", "-1"], "--serve-seconds"),
        (["--port", "0"], "--port"),
        (["--speed", "0"], "--speed"),
        (["--html", str(tmp_path)], "--html"),
    ):
        assert main(["view", str(missing), "--no-open", *extra]) == 2
        assert flag in capsys.readouterr().err


FACTORIES = {  # name → (body of the factory module, text the error must contain)
    "raises": ("def make():\n    raise RuntimeError('cluster down')", "cluster down"),
    "needs_args": ("def make(address):\n    return None", "FACTORY() failed"),
    "not_an_executor": ("def make():\n    return 42", "no submit()"),
    "submit_raises": (
        "class E:\n    def submit(self, fn):\n        raise OSError('no workers')\n"
        "def make():\n    return E()",
        "no workers",
    ),
    "no_future": (
        "class E:\n    def submit(self, fn):\n        return 7\ndef make():\n    return E()",
        "future",
    ),
}


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_a_broken_executor_is_refused_before_the_sweep(tmp_path, capsys, monkeypatch, name):
    body, text = FACTORIES[name]
    mod = tmp_path / "mods"
    mod.mkdir()
    (mod / f"ex_{name}.py").write_text(textwrap.dedent(body) + "\n")
    monkeypatch.syspath_prepend(str(mod))
    out = tmp_path / "sweep"
    argv = ["sweep", "--n-k", "3", "--n-t", "3", "--no-progress", "--out", str(out)]
    assert main([*argv, "--executor", f"ex_{name}:make"]) == 2
    err = capsys.readouterr().err
    assert "--executor" in err and text in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.slow
def test_ctrl_c_during_the_landing_solve_is_130_and_one_line(tmp_path):
    out = tmp_path / "land"
    # SIGINT from inside the CasADi set-up of the landing NLP (deterministic; a timed signal
    # from outside lands before or after it depending on the machine). CasADi may print its
    # own one-line warning about the interrupt; jumpctl prints one line.
    code = (
        "import os, signal, sys\n"
        "import casadi\n"
        "_nlpsol = casadi.nlpsol\n"
        "def _interrupting_nlpsol(*a, **k):\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    return _nlpsol(*a, **k)\n"
        "casadi.nlpsol = _interrupting_nlpsol\n"
        "from jumpctl.cli import main\n"
        "sys.exit(main())\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "land", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # the chapter's jump is simulated and the landing's derivative blocks compiled before the
    # interrupt (a cold cache beside other jobs took over 60 s): the limit is not the point
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    ours = [line for line in err.splitlines() if line.startswith("jumpctl")]
    assert "Traceback" not in err and ours == ["jumpctl: interrupted; nothing was written"], err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
