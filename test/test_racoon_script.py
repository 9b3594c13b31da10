"""The `./racoon` entry script: usage, bad input, the environment it prints."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

from racoon_testing import RACOON, ROOT


def racoon(*args: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(RACOON), *args], capture_output=True, text=True, timeout=120, env={**os.environ, **env}, cwd=ROOT
    )


def test_unknown_verb_prints_usage_and_fails() -> None:
    result = racoon("frobnicate")
    assert result.returncode == 2
    assert "unknown verb 'frobnicate'" in result.stderr
    assert "usage: ./racoon VERB" in result.stderr


def test_help_lists_the_two_main_commands() -> None:
    result = racoon("help")
    assert result.returncode == 0
    assert "  run " in result.stdout
    assert "  test " in result.stdout


def test_racoon_python_of_another_version_is_refused(tmp_path: Path) -> None:
    # A stand-in interpreter that reports Python 3.11, as a real one would.
    fake = tmp_path / "python3.11"
    fake.write_text(
        f"#!{sys.executable}\nimport sys\nsys.version_info = (3, 11, 9, 'final', 0)\n"
        "exec(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[1] == '-c' else None\n"
    )
    fake.chmod(0o755)
    result = racoon("setup", RACOON_PYTHON=str(fake))
    assert result.returncode == 3
    assert f"RACOON_PYTHON={fake} is Python 3.11.9; RACOON needs Python 3.12" in result.stderr


def test_racoon_python_that_does_not_exist_is_refused() -> None:
    result = racoon("setup", RACOON_PYTHON="/nonexistent/python3.12")
    assert result.returncode == 3
    assert "does not exist or is not executable" in result.stderr


def test_env_prints_lines_that_make_the_workspace_importable() -> None:
    result = racoon("env")
    assert result.returncode == 0, result.stderr
    assert "install/local_setup.bash" in result.stdout
    probe = "import racoon_msgs.msg, racoon_common.qos, racoon_bringup.introspection; print('importable')"
    shell = subprocess.run(
        ["bash", "-c", f"source /dev/stdin <<'ENV'\n{result.stdout}ENV\npython -c \"{probe}\""],
        capture_output=True,
        text=True,
        timeout=60,
        env={"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")},
    )
    assert shell.returncode == 0, shell.stderr
    assert "importable" in shell.stdout


def test_exec_of_an_unknown_executable_is_refused() -> None:
    result = racoon("exec", "racoon_bringup", "nonexistent")
    assert result.returncode == 2
    assert "no executable 'nonexistent' in package 'racoon_bringup'" in result.stderr


def test_run_flies_only_the_capture_scenario_and_says_where_the_others_are() -> None:
    result = racoon("run", "teleop")  # the mission itself runs in test_lab.py
    assert result.returncode == 2
    assert "./racoon run flies the capture scenario; for another one use ./racoon lab SCENARIO" in result.stderr


def test_bench_help_lists_every_benchmark_with_its_description() -> None:
    benchmarks = sorted((ROOT / "bench").glob("*.py"))
    assert benchmarks
    for flag in ("--help", "-h"):
        result = racoon("bench", flag)
        assert result.returncode == 0, result.stderr
        lines = result.stdout.splitlines()
        assert lines[0].startswith("usage: ./racoon bench [NAME...]"), result.stdout
        for script in benchmarks:
            docstring = ast.get_docstring(ast.parse(script.read_text()))
            assert docstring, f"{script.name} has no docstring"
            summary = docstring.splitlines()[0].strip()
            assert any(line.split() == [script.stem, *summary.split()] for line in lines), (script.stem, result.stdout)


def test_bench_of_an_unknown_name_is_refused_and_points_to_the_list() -> None:
    result = racoon("bench", "nonexistent")
    assert result.returncode == 2
    assert "no benchmark bench/nonexistent.py (./racoon bench --help lists them)" in result.stderr
