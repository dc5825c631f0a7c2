"""A stop asked for while a program is still importing ends it at once, quietly
(slipctl.start): before, a Ctrl-C in the 1-3 s of imports ended in a
``KeyboardInterrupt`` traceback from wherever the import was, and an import that
swallows the exception would have left the program running with no stop pending.
Worse, a program started with SIGINT ignored (every background job of a script,
``ros2 run ... &``, and CI's test processes) keeps ignoring it until the node's own
handlers are installed: a Ctrl-C or ``kill -INT`` in the imports was lost and the node
ran on for good (issue 28, item 7; the CI failure of session 20: a path_follower
signalled while starting never stopped).

Each test starts a Python process that runs :func:`slipctl.start.start` on a module
written here whose import announces itself on stdout and then blocks: the signal
certainly arrives during the import.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

BLOCKING_IMPORT = '''
import sys, time
print("importing", flush=True)
{body}

def main():
    print("main ran", flush=True)
    return 5
'''
#: An import that sleeps; one that swallows the KeyboardInterrupt and sleeps again.
SLEEPS = "time.sleep(60)"
SWALLOWS = """try:
    time.sleep(60)
except BaseException:
    pass
time.sleep(60)"""


def run_stopped(tmp_path: Path, body: str, sig: signal.Signals, program: str,
                stop_status: int, restore: bool, ignored: bool = False
                ) -> tuple[int, str, str]:
    """Start ``start()`` on a blocking module (with SIGINT ignored from its start when
    ``ignored``), signal it once the import has begun; (exit status, stdout, stderr)."""
    (tmp_path / "blocking_module.py").write_text(BLOCKING_IMPORT.format(body=body))
    code = ("import sys; from slipctl.start import start; "
            f"sys.exit(start('blocking_module', {program!r}, {stop_status}, {restore}))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    argv = [sys.executable, "-c", code]
    if ignored:       # what a shell does to a background job: SIGINT ignored, inherited
        argv = ["sh", "-c", 'trap "" INT; exec "$0" "$@"', *argv]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "importing"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_node_stopped_while_importing_exits_0_with_one_line(tmp_path: Path,
                                                              sig: signal.Signals) -> None:
    status, out, err = run_stopped(tmp_path, SLEEPS, sig, "path_follower", 0, False)
    assert status == 0
    assert "main ran" not in out
    assert err.strip() == f"path_follower: stopped by {sig.name} while starting"


def test_an_import_that_swallows_the_interrupt_still_stops(tmp_path: Path) -> None:
    # with Python's own handler the KeyboardInterrupt would be caught by the module and
    # the program would go on (60 s more here, for ever for a node)
    status, _out, err = run_stopped(tmp_path, SWALLOWS, signal.SIGINT, "recorder", 0, False)
    assert status == 0
    assert "Traceback" not in err and "stopped by SIGINT" in err


def test_a_node_started_with_sigint_ignored_still_stops_on_it(tmp_path: Path) -> None:
    # Python keeps an inherited SIG_IGN for SIGINT: before slipctl.start the signal was
    # lost and the program ran on (here it would print "main ran" after 60 s)
    status, out, err = run_stopped(tmp_path, SLEEPS, signal.SIGINT, "controller", 0, False,
                                   ignored=True)
    assert status == 0 and "main ran" not in out
    assert err.strip() == "controller: stopped by SIGINT while starting"


def test_the_command_line_stopped_while_importing_exits_130(tmp_path: Path) -> None:
    # 130 = 128 + SIGINT, what `slipctl` returns when interrupted later (cli.main)
    status, _out, err = run_stopped(tmp_path, SLEEPS, signal.SIGINT, "slipctl", 130, True)
    assert status == 130
    assert err.strip() == "slipctl: stopped by SIGINT while starting"


def test_after_the_import_main_runs_and_its_status_is_returned(tmp_path: Path) -> None:
    (tmp_path / "quick_module.py").write_text("def main():\n    return 5\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    got = subprocess.run([sys.executable, "-c", "import sys; from slipctl.start import start; "
                          "sys.exit(start('quick_module', 'quick', 0, True))"],
                         env=env, capture_output=True, text=True, timeout=60, check=False)
    assert got.returncode == 5, got.stderr


def test_every_executable_of_setup_py_goes_through_start() -> None:
    import ast

    import slipctl.start

    tree = ast.parse((Path(__file__).resolve().parents[2] / "setup.py").read_text())
    table = next(node.value for node in ast.walk(tree) if isinstance(node, ast.Assign)
                 and getattr(node.targets[0], "id", "") == "EXECUTABLES")
    entries = ast.literal_eval(table)
    assert entries and all(v == f"slipctl.start:{k}" for k, v in entries.items()), entries
    assert all(callable(getattr(slipctl.start, k)) for k in entries)
