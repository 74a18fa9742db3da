"""The dispatcher imports only the command it runs (start-up time of every command)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

from depthnav.cli.main import COMMAND_MODULES, _named_command, build_parser


def test_named_command_skips_global_options():
    assert _named_command(["-v", "scan", "f.png"]) == "scan"
    assert _named_command(["--help"]) is None
    assert _named_command(["sacn"]) is None  # unknown: all are registered, argparse says so
    assert _named_command(["--", "scan"]) is None


def test_only_the_named_command_is_registered():
    sub = next(a for a in build_parser(["scan", "x.png"])._actions
               if a.dest == "command")
    assert list(sub.choices) == ["scan"]
    sub_all = next(a for a in build_parser(["--help"])._actions if a.dest == "command")
    assert list(sub_all.choices) == list(COMMAND_MODULES)


def test_scan_does_not_load_the_navigation_stack():
    code = ("import sys; from depthnav.cli.main import build_parser; build_parser(['scan']); "
            "print(sorted({m.split('.')[1] for m in sys.modules if m.startswith('depthnav.')}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    layers = ast.literal_eval(out)  # the list the child printed
    assert "nav" not in layers and "apps" not in layers and "sim" not in layers, layers


def test_sigterm_inside_numba_compiler_waits_until_it_is_done(monkeypatch, capsys):
    """SIGTERM (or Ctrl-C) while numba compiles or loads a kernel once left the process
    hanging; it is now raised as soon as numba's compiler lock is released."""
    import os
    import signal
    import time
    import types

    import depthnav.cli.main as cli_main

    lock_module = pytest.importorskip("numba.core.compiler_lock")
    events = []

    def run(args):
        with lock_module.global_compiler_lock:
            os.kill(os.getpid(), signal.SIGTERM)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 0.3:  # the handler runs here: deferred
                time.sleep(0.01)
            events.append("the compiler finished")
        deadline = time.monotonic() + 30  # a hang guard: the interrupt comes within 50 ms
        while time.monotonic() < deadline:
            time.sleep(0.01)
        events.append("not interrupted")
        return 0

    def register(sub):
        sub.add_parser("fake-compile").set_defaults(func=run)

    monkeypatch.setitem(sys.modules, "fake_compile_cmd", types.SimpleNamespace(register=register))
    monkeypatch.setitem(COMMAND_MODULES, "fake-compile", "fake_compile_cmd")
    assert cli_main.main(["fake-compile"]) == 143
    assert events == ["the compiler finished"]
    assert "terminated; no partial output was left behind" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is not None  # handlers restored
