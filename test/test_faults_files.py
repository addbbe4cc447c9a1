"""Hostile parameter files and efficiency maps: every one is refused in one
line naming the file, quickly, and nothing hangs on a FIFO or a device."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
from chain_model_py.efficiency_map import EfficiencyMap, EfficiencyMapError

from chain_model_py import ParameterError, ParameterFileError, load_params

from .conftest import PARAMS_FILE, installed


def _alias_bomb(levels: int = 13, width: int = 9) -> str:
    lines = ["chain_drive:", "  ros__parameters:", '    a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels):
        lines.append(f"    a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    lines.append(f"    sprocket_sets:\n      names: *a{levels - 1}")
    return "\n".join(lines) + "\n"


HOSTILE_TEXT = {
    "alias bomb": (_alias_bomb(), "more than 100 aliases"),
    "deep lists": ("chain_drive:\n  ros__parameters:\n    x: " + "[" * 5000 + "]" * 5000 + "\n", "nested deeper"),
    "deep mappings": (
        "chain_drive:\n  ros__parameters:\n" + "".join("  " * (i + 2) + f"k{i}:\n" for i in range(100)),
        "nested deeper",
    ),
    "huge": ("chain_drive:\n  ros__parameters:\n" + "    # padding\n" * 100_000, "over the limit"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_TEXT))
def test_costly_yaml_is_refused_quickly(tmp_path: Path, case: str) -> None:
    text, fragment = HOSTILE_TEXT[case]
    path = tmp_path / "p.yaml"
    path.write_text(text)
    start = time.monotonic()
    with pytest.raises(ParameterFileError) as info:
        load_params(str(path))
    elapsed = time.monotonic() - start
    message = str(info.value)
    assert message.startswith(f"{path}: ") and fragment in message and "\n" not in message
    # Not a timing requirement on the host: a hang would be minutes, not seconds.
    assert elapsed < 30


def test_a_value_of_any_size_is_quoted_briefly(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(f"chain_drive:\n  ros__parameters:\n    sprocket_set: {'x' * 4000}\n")
    with pytest.raises(ParameterError) as info:
        load_params(str(path))
    assert "no set named" in str(info.value) and len(str(info.value)) < 400
    path.write_text(f"chain_drive:\n  ros__parameters:\n    sprocket_set: {'x' * 100_000}\n")
    with pytest.raises(ParameterError, match="100000 characters long, over the limit of 4096"):
        load_params(str(path))


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b'chain_drive:\n  ros__parameters:\n    sprocket_set: "caf\xe9"\n', r"not UTF-8 text \(byte 54, line 3\)"),
        (bytes(range(256)) * 4, "not UTF-8"),
    ],
)
def test_bytes_that_are_not_utf8(tmp_path: Path, content: bytes, fragment: str) -> None:
    path = tmp_path / "p.yaml"
    path.write_bytes(content)
    with pytest.raises(ParameterFileError, match=fragment):
        load_params(str(path))


def _special_files(tmp_path: Path) -> dict[str, str]:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    return {"fifo": str(fifo), "directory": str(tmp_path), "device": "/dev/zero"}


@pytest.mark.parametrize("kind", ["fifo", "directory", "device"])
def test_special_files_are_refused_without_blocking(tmp_path: Path, kind: str) -> None:
    path = _special_files(tmp_path)[kind]
    with pytest.raises(ParameterFileError, match="cannot read parameter file"):
        load_params(path)
    with pytest.raises(EfficiencyMapError, match="cannot read efficiency map"):
        EfficiencyMap.from_csv(path)


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"speed_rad_s,20,50\n" + b"1," + b"9" * 200_000 + b",0.9\n", "field larger than field limit"),
        (b"speed_rad_s,20,50\n100,0.97,\xff\xfe\n", "not UTF-8"),
        (b"speed_rad_s,20,50\n" + b"100,0.97,0.98\n" * 80_000, "over the limit"),
        (b'speed_rad_s,20,50\n100,"0.97\n', "needs a header and at least two rows"),
    ],
)
def test_hostile_efficiency_maps(tmp_path: Path, content: bytes, fragment: str) -> None:
    path = tmp_path / "map.csv"
    path.write_bytes(content)
    with pytest.raises(EfficiencyMapError) as info:
        EfficiencyMap.from_csv(str(path))
    assert str(info.value).startswith(str(path)) and fragment in str(info.value)
    assert len(str(info.value)) < 400


def evaluate_with(path: Path) -> subprocess.CompletedProcess[str]:
    """``chain-model eval`` with a parameter file, as a user runs it."""
    return subprocess.run(
        [installed("chain-model"), "eval", "--speed", "300", "--torque", "100", "--params", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_chain_model_refuses_a_hostile_file_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(_alias_bomb())
    run = evaluate_with(path)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and str(path) in run.stderr and "aliases" in run.stderr


def test_unknown_keys_warn_and_run_in_the_cli_as_in_the_node(tmp_path: Path) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text(PARAMS_FILE.read_text().replace("      c: 98.687", "      cc: 98.687"))
    run = evaluate_with(path)
    assert run.returncode == 0, run.stderr
    assert run.stderr.strip() == (
        f"chain-model: warning: {path}: ignoring unknown parameter 'efficiency.cc' (did you mean 'efficiency.c'?)"
    )
