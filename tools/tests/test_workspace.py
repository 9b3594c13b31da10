"""The setup tool's decisions: when the venv is rebuilt, what the CMake fix rewrites, what triggers a build."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import workspace

ROOT_VENV = Path(__file__).resolve().parents[2] / ".venv"


@pytest.fixture
def venv(tmp_path: Path) -> Path:
    """A venv-shaped folder whose bin/python is the interpreter running the tests."""
    root = tmp_path / ".venv"
    (root / "bin").mkdir(parents=True)
    (root / "bin" / "python").symlink_to(sys.executable)
    return root


def write_stamp(venv: Path, python: str = "3.12.1", digest: str = "abc") -> None:
    (venv / workspace.VENV_STAMP).write_text(json.dumps({"python": python, "requirements_sha256": digest}))


def test_venv_states(tmp_path: Path, venv: Path) -> None:
    assert workspace.venv_state(tmp_path / "absent", "abc", "3.12.1") == "missing"
    assert workspace.venv_state(venv, "abc", "3.12.1") == "incomplete"  # a run died before the stamp
    write_stamp(venv)
    assert workspace.venv_state(venv, "abc", "3.12.1") == "ok"
    assert workspace.venv_state(venv, "def", "3.12.1") == "stale"
    assert workspace.venv_state(venv, "abc", "3.12.4") == "other-python"
    (venv / "bin" / "python").unlink()
    (venv / "bin" / "python").symlink_to(venv / "gone")
    assert workspace.venv_state(venv, "abc", "3.12.1") == "broken"


def test_a_corrupt_stamp_counts_as_incomplete(venv: Path) -> None:
    (venv / workspace.VENV_STAMP).write_text("{not json")
    assert workspace.venv_state(venv, "abc", "3.12.1") == "incomplete"


def test_cmake_fix_rewrites_both_paths_once(tmp_path: Path) -> None:
    share = tmp_path / "share"
    (share / "std_msgs" / "cmake").mkdir(parents=True)
    export = share / "std_msgs" / "cmake" / "export_std_msgs__rosidl_generator_pyExport.cmake"
    export.write_text(
        f'INTERFACE_INCLUDE_DIRECTORIES "{workspace.WHEEL_PYTHON_INCLUDE};{workspace.WHEEL_NUMPY_INCLUDE}"\n'
    )
    untouched = share / "std_msgs" / "cmake" / "other.cmake"
    untouched.write_text("set(X 1)\n")
    changed = workspace.fix_cmake_exports(share, "/venv/include/python3.12", "/venv/numpy/include")
    assert changed == [export]
    assert export.read_text() == 'INTERFACE_INCLUDE_DIRECTORIES "/venv/include/python3.12;/venv/numpy/include"\n'
    assert workspace.fix_cmake_exports(share, "/venv/include/python3.12", "/venv/numpy/include") == []
    assert untouched.read_text() == "set(X 1)\n"


def test_build_inputs_leave_python_sources_and_tests_out(tmp_path: Path) -> None:
    package = tmp_path / "racoon_demo"
    files = ["package.xml", "setup.py", "setup.cfg", "resource/racoon_demo", "config/demo.yaml", "msg/Demo.msg"]
    sources = ["racoon_demo/__init__.py", "racoon_demo/core.py", "test/test_core.py"]
    for relative in files + sources:
        path = package / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(relative)
    names = {str(p.relative_to(package)) for p in workspace.build_inputs(tmp_path)}
    assert names == set(files)
    before = workspace.sha256_of_files(workspace.build_inputs(tmp_path), tmp_path)
    (package / "racoon_demo" / "core.py").write_text("changed")
    assert workspace.sha256_of_files(workspace.build_inputs(tmp_path), tmp_path) == before
    (package / "config" / "demo.yaml").write_text("changed")
    assert workspace.sha256_of_files(workspace.build_inputs(tmp_path), tmp_path) != before


def test_the_import_probe_reports_what_is_missing(tmp_path: Path) -> None:
    fake = tmp_path / ".venv"
    (fake / "bin").mkdir(parents=True)
    python = fake / "bin" / "python"
    python.write_text(
        "#!/bin/sh\necho 'Traceback ...' >&2\necho \"ModuleNotFoundError: No module named 'rclpy'\" >&2\nexit 1\n"
    )
    python.chmod(0o755)
    assert workspace.probe_venv(fake) == "ModuleNotFoundError: No module named 'rclpy'"
    assert workspace.probe_venv(ROOT_VENV) is None  # the project's own venv imports the whole stack
