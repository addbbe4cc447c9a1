"""Ctrl-C and SIGTERM on chain-bag and chain-topic at a spread of moments
from their first line on (imports, start-up, work): at most one line, never
a traceback, the same exit status each time.

The moment a program's first line has run is read from the kernel: it
catches SIGTERM from then on (SigCgt in /proc/PID/status), which Python
itself never does.  Before that Python is still starting, and ends as
Python does."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .conftest import ROOT
from .ros_graph import executable, ros_domain, ros_env, wait_until_it_catches_sigterm

DELAYS_S = (0.0, 0.01, 0.03, 0.06, 0.1, 0.2, 0.35, 0.5, 0.8, 1.2)


def interrupted(args: list[str], delay_s: float, sig: int, domain: int) -> subprocess.CompletedProcess[str]:
    popen = subprocess.Popen(args, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_until_it_catches_sigterm(popen)
    time.sleep(delay_s)
    popen.send_signal(sig)
    out, err = popen.communicate(timeout=60)
    return subprocess.CompletedProcess(args, popen.returncode, out, err)


def spread(args: list[str]) -> list[tuple[float, subprocess.CompletedProcess[str]]]:
    """The program interrupted at each delay, SIGINT and SIGTERM in turn."""
    with ros_domain() as domain:
        return [
            (d, interrupted(args, d, signal.SIGINT if i % 2 == 0 else signal.SIGTERM, domain))
            for i, d in enumerate(DELAYS_S)
        ]


def assert_quiet(runs: list[tuple[float, subprocess.CompletedProcess[str]]], status: int, line: str = "") -> None:
    for delay, run in runs:
        assert "Traceback" not in run.stderr, (delay, run.stderr)
        assert run.stderr.count("\n") <= 1, (delay, run.stderr)
        assert run.returncode == status, (delay, run.returncode, run.stderr)
        if line:
            assert line in run.stderr, (delay, run.stderr)


@pytest.mark.parametrize(
    "args",
    [
        ["chain-topic", "echo", "quiet/topic"],
        ["chain-topic", "pub", "engine/speed", "100", "--rate", "200"],
        ["chain-bag", "play", str(ROOT / "bags" / "ride_cycle.mcap"), "--delay", "0"],
    ],
    ids=["topic-echo", "topic-pub", "bag-play"],
)
def test_tools_that_run_until_a_signal_end_with_0(args: list[str]) -> None:
    program = executable("chain_drive", args[0])
    assert_quiet(spread([program, *args[1:]]), 0)


def test_record_ends_with_0_and_says_what_it_wrote(tmp_path: Path) -> None:
    program = executable("chain_drive", "chain-bag")
    with ros_domain() as domain:
        runs = []
        for i, d in enumerate(DELAYS_S):
            out = tmp_path / f"r{i}.mcap"
            runs.append((d, interrupted([program, "record", "-o", str(out)], d, signal.SIGTERM, domain)))
        # Once its file exists the recorder has its own handlers: it
        # finishes the file and says so.
        out = tmp_path / "open.mcap"
        popen = subprocess.Popen(
            [program, "record", "-o", str(out)], env=ros_env(domain), stderr=subprocess.PIPE, text=True
        )
        deadline = time.monotonic() + 60
        while not out.exists():
            assert time.monotonic() < deadline and popen.poll() is None, "the recorder never opened its file"
            time.sleep(0.01)
        popen.send_signal(signal.SIGINT)
        _, err = popen.communicate(timeout=60)
    assert_quiet(runs, 0)
    assert popen.returncode == 0 and err == f"wrote 0 messages to {out}\n"


def test_a_file_command_says_it_was_interrupted() -> None:
    """replay takes about a second here: interrupted, it exits 130 with one
    line; finished first, it is a plain success."""
    program = executable("chain_drive", "chain-bag")
    runs = spread([program, "replay", str(ROOT / "bags" / "ride_cycle.mcap")])
    stopped = [(d, r) for d, r in runs if r.returncode != 0]
    finished = [(d, r) for d, r in runs if r.returncode == 0]
    assert_quiet(stopped, 130, "chain-bag: interrupted")
    assert all(r.stdout == "" for _, r in stopped)
    assert all("1950 ticks" in r.stdout for _, r in finished)
    assert stopped and stopped[0][0] == 0.0


def test_a_file_command_interrupted_mid_write_leaves_no_partial_file(tmp_path: Path) -> None:
    """The signal lands while an output's partial file is open (sent by the
    program to itself, so that it always does): the handler that ends the
    process at once removes the partial, as a failed write does."""
    script = (
        "import os, signal, sys, time\n"
        "from chain_drive.entry import exit_on_signal\n"
        "from chain_model_py.outputs import output_file\n"
        "exit_on_signal(130, 'chain-bag: interrupted')\n"
        "with output_file(sys.argv[1]) as partial:\n"
        "    open(partial, 'w').write('half')\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    time.sleep(30)\n"
    )
    target = tmp_path / "out.mcap"
    done = subprocess.run(
        [sys.executable, "-c", script, str(target)], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 130 and done.stderr == "chain-bag: interrupted\n"
    assert list(tmp_path.iterdir()) == []
