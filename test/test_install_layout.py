"""ROS-native packaging: every console entry point is installed where `ros2 run` looks for it."""

from __future__ import annotations

import ast
import os
import xml.etree.ElementTree as ET
from pathlib import Path

from racoon_testing import ROOT

PACKAGES = sorted(p.parent for p in ROOT.glob("racoon_*/package.xml"))


def console_scripts(setup_py: Path) -> list[str]:
    """Executable names declared in a setup.py's ``entry_points={"console_scripts": [...]}``."""
    names: list[str] = []
    for node in ast.walk(ast.parse(setup_py.read_text())):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    names += [ast.literal_eval(item).split("=")[0].strip() for item in value.elts]
    return names


def test_every_package_is_format_3_with_a_valid_maintainer() -> None:
    assert {p.name for p in PACKAGES} >= {
        "racoon_msgs", "racoon_common", "racoon_dynamics", "racoon_obdh", "racoon_relay", "racoon_mcc",
        "racoon_bringup",
    }  # fmt: skip
    for package in PACKAGES:
        root = ET.parse(package / "package.xml").getroot()
        assert root.get("format") == "3", package
        assert root.findtext("name") == package.name
        email = root.find("maintainer").get("email")
        assert "@" in email and "." in email.split("@")[1], (package, email)


def test_every_entry_point_is_an_executable_under_lib() -> None:
    checked = 0
    for package in PACKAGES:
        setup_py = package / "setup.py"
        if not setup_py.exists():
            continue
        for name in console_scripts(setup_py):
            program = ROOT / "install" / package.name / "lib" / package.name / name
            assert program.is_file(), f"{package.name}: entry point {name} not installed at {program}"
            assert os.access(program, os.X_OK), program
            checked += 1
    assert checked >= 2  # at least the introspection tools; later issues add the nodes


def test_ament_index_knows_every_package() -> None:
    for package in PACKAGES:
        marker = ROOT / "install" / package.name / "share" / "ament_index" / "resource_index" / "packages"
        assert (marker / package.name).exists(), package.name
