"""The dispatcher imports only the command it runs (start-up time of every command)."""

from __future__ import annotations

import ast
import subprocess
import sys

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
