"""Set up RACOON's workspace: the Python 3.12 venv, the ROS 2 Jazzy wheels, and the colcon build.

Run by ``./racoon`` with a Python 3.12 interpreter; standard library only, because it runs before
the venv exists. Every step is idempotent and skipped when its inputs have not changed:

1. ``.venv``: created with the given interpreter; the requirements installed with pip. A stamp
   file, written last, records the interpreter version and the requirements' digest, so a half-made
   venv (no stamp) or a broken one (its python does not run, or the stack does not import) is
   removed and made again.
2. The CMake-export fix (docs/architecture.md §8): the message wheels' exported CMake targets name the build
   machine's Python and numpy include directories; they are rewritten to this venv's.
3. ``colcon build --symlink-install`` of every ``racoon_*`` package into ``build/`` and
   ``install/``, skipped when no build input (package.xml, CMakeLists.txt, setup.py/cfg, .msg,
   data files) changed. Python sources need no rebuild: symlink installs point at them.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV_STAMP = ".racoon-venv.json"
BUILD_STAMP = ".racoon-build.json"
REQUIRED_PYTHON = (3, 12)
# Build-machine paths baked into the PyPI message wheels' CMake exports (docs/architecture.md §8).
WHEEL_PYTHON_INCLUDE = "/opt/python/cp312-cp312/include/python3.12"
WHEEL_NUMPY_INCLUDE = "/opt/python/cp312-cp312/lib/python3.12/site-packages/numpy/_core/include"
# What the venv must be able to import for the lab to work at all.
PROBE_IMPORTS = "import rclpy, pinocchio, coal, proxsuite, filterpy, rosbags, mcap, numpy, colcon_core"


class SetupError(RuntimeError):
    """A setup step failed; the message says what and how to go on."""


def log(message: str) -> None:
    print(f"[racoon setup] {message}", file=sys.stderr, flush=True)


def sha256_of_files(paths: Iterable[Path], root: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


# --- 1. the venv -------------------------------------------------------------------------------


def venv_python(venv: Path) -> Path:
    return venv / "bin" / "python"


def read_stamp(path: Path) -> dict[str, str] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def venv_state(venv: Path, requirements_digest: str, python_version: str) -> str:
    """``ok``, ``missing``, ``incomplete`` (no stamp: a run died half-way), ``broken`` (its python
    does not run), ``other-python`` (made with another interpreter) or ``stale`` (requirements
    changed)."""
    if not venv.exists():
        return "missing"
    stamp = read_stamp(venv / VENV_STAMP)
    if stamp is None:
        return "incomplete"
    python = venv_python(venv)
    try:
        ran = subprocess.run([str(python), "-c", "pass"], capture_output=True, timeout=60).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ran = False
    if not ran:
        return "broken"
    if stamp.get("python") != python_version:
        return "other-python"
    if stamp.get("requirements_sha256") != requirements_digest:
        return "stale"
    return "ok"


def run(command: list[str], *, env: dict[str, str] | None = None, log_file: Path | None = None) -> None:
    """Run a setup command; on failure show the end of its output and raise."""
    log("$ " + " ".join(command))
    if log_file is None:
        result = subprocess.run(command, env=env)
        if result.returncode != 0:
            raise SetupError(f"command failed with exit code {result.returncode}: {' '.join(command)}")
        return
    log_file.parent.mkdir(parents=True, exist_ok=True)
    with log_file.open("w") as out:
        result = subprocess.run(command, env=env, stdout=out, stderr=subprocess.STDOUT)
    if result.returncode != 0:
        tail = "\n".join(log_file.read_text(errors="replace").splitlines()[-40:])
        raise SetupError(f"command failed with exit code {result.returncode} (full log: {log_file}):\n{tail}")


def make_venv(venv: Path, base_python: str) -> None:
    if venv.exists():
        shutil.rmtree(venv)
    run([base_python, "-m", "venv", str(venv)])
    # colcon must not crawl the venv for package.xml files (the ROS wheels ship many).
    (venv / "COLCON_IGNORE").touch()


def install_requirements(venv: Path, requirements: Path, log_dir: Path) -> None:
    python = str(venv_python(venv))
    run([python, "-m", "pip", "install", "--disable-pip-version-check", "-q", "--upgrade", "pip==26.3"])
    run(
        [python, "-m", "pip", "install", "--disable-pip-version-check", "-r", str(requirements)],
        log_file=log_dir / "pip-install.log",
    )


def probe_venv(venv: Path) -> str | None:
    """None when the stack imports, else the error text."""
    result = subprocess.run([str(venv_python(venv)), "-c", PROBE_IMPORTS], capture_output=True, text=True)
    return None if result.returncode == 0 else (result.stderr.strip().splitlines() or ["(no output)"])[-1]


# --- 2. the CMake-export fix -------------------------------------------------------------------


def fix_cmake_exports(share: Path, python_include: str, numpy_include: str) -> list[Path]:
    """Rewrite the wheels' build-machine include paths in ``share/**/cmake/*.cmake``.

    Returns the files changed (none on a second run). Writes only inside ``share``.
    """
    changed: list[Path] = []
    for path in sorted(share.glob("*/cmake/*.cmake")):
        text = path.read_text()
        if WHEEL_PYTHON_INCLUDE not in text and WHEEL_NUMPY_INCLUDE not in text:
            continue
        # The numpy path contains the python prefix, so it is replaced first.
        text = text.replace(WHEEL_NUMPY_INCLUDE, numpy_include).replace(WHEEL_PYTHON_INCLUDE, python_include)
        path.write_text(text)
        changed.append(path)
    return changed


def venv_include_dirs(venv: Path) -> tuple[str, str]:
    code = "import sysconfig, numpy; print(sysconfig.get_paths()['include']); print(numpy.get_include())"
    out = subprocess.run([str(venv_python(venv)), "-c", code], capture_output=True, text=True, check=True).stdout
    python_include, numpy_include = out.split()
    return python_include, numpy_include


# --- 3. the colcon build -----------------------------------------------------------------------


def package_dirs(root: Path) -> list[Path]:
    return sorted(p.parent for p in root.glob("racoon_*/package.xml"))


def build_inputs(root: Path) -> list[Path]:
    """Files whose change needs a colcon build. Python sources are symlinked, so they do not."""
    inputs: list[Path] = []
    for package in package_dirs(root):
        for path in package.rglob("*"):
            relative = path.relative_to(package)
            if not path.is_file() or "__pycache__" in relative.parts or relative.parts[0] == "test":
                continue
            if path.suffix in {".py", ".pyc"} and path.name != "setup.py":
                continue
            inputs.append(path)
    return inputs


def build_env(venv: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["VIRTUAL_ENV"] = str(venv)
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    # The venv is the underlay: the ROS wheels put their share/ and lib/ there.
    env["AMENT_PREFIX_PATH"] = str(venv)
    env["CMAKE_PREFIX_PATH"] = str(venv)
    env.pop("PYTHONPATH", None)
    return env


def colcon_build(root: Path, venv: Path) -> None:
    packages = package_dirs(root)
    command = [
        str(venv / "bin" / "colcon"),
        "--log-base",
        str(root / "log"),
        "build",
        "--symlink-install",
        "--build-base",
        str(root / "build"),
        "--install-base",
        str(root / "install"),
        "--base-paths",
        *[str(p) for p in packages],
        "--event-handlers",
        "console_cohesion+",
        "--cmake-args",
        f"-DPython3_EXECUTABLE={venv_python(venv)}",
        "-DBUILD_TESTING=OFF",
    ]
    run(command, env=build_env(venv), log_file=root / "log" / "colcon-build.log")


# --- the steps together ------------------------------------------------------------------------


def python_version_of(python: str) -> tuple[int, int, int]:
    out = subprocess.run(
        [python, "-c", "import sys; print(*sys.version_info[:3])"], capture_output=True, text=True, check=True
    ).stdout
    major, minor, micro = (int(x) for x in out.split())
    return major, minor, micro


def setup(root: Path, base_python: str, *, probe: bool) -> None:
    started = time.monotonic()
    venv = root / ".venv"
    requirements = root / "requirements.txt"
    version = ".".join(str(x) for x in python_version_of(base_python))
    if tuple(int(x) for x in version.split(".")[:2]) != REQUIRED_PYTHON:
        raise SetupError(f"{base_python} is Python {version}; RACOON needs Python 3.12")
    requirements_digest = sha256_of_files([requirements], root)

    state = venv_state(venv, requirements_digest, version)
    if state == "ok" and probe:
        error = probe_venv(venv)
        if error is not None:
            log(f".venv does not import its stack ({error}): rebuilding it")
            state = "broken"
    if state != "ok":
        if state in {"missing", "incomplete", "broken", "other-python"}:
            if state != "missing":
                log(f".venv is {state}: removing it and making it again")
            log(f"creating .venv with Python {version} ({base_python}); the first install takes a few minutes")
            make_venv(venv, base_python)
        else:
            log("requirements.txt changed: updating .venv")
        (venv / VENV_STAMP).unlink(missing_ok=True)
        install_requirements(venv, requirements, root / "log")
        python_include, numpy_include = venv_include_dirs(venv)
        fixed = fix_cmake_exports(venv / "share", python_include, numpy_include)
        log(f"fixed the build-machine include paths in {len(fixed)} CMake export files")
        error = probe_venv(venv)
        if error is not None:
            raise SetupError(f"the new .venv does not import its stack: {error}")
        stamp = {"python": version, "requirements_sha256": requirements_digest}
        (venv / VENV_STAMP).write_text(json.dumps(stamp, indent=2) + "\n")
        (root / "install" / BUILD_STAMP).unlink(missing_ok=True)

    inputs_digest = sha256_of_files(build_inputs(root), root)
    build_stamp = read_stamp(root / "install" / BUILD_STAMP)
    packages = [p.name for p in package_dirs(root)]
    up_to_date = (
        build_stamp is not None
        and build_stamp.get("inputs_sha256") == inputs_digest
        and all((root / "install" / name).is_dir() for name in packages)
    )
    if not up_to_date:
        log(f"building {len(packages)} packages with colcon: {', '.join(packages)}")
        (root / "install" / BUILD_STAMP).unlink(missing_ok=True)
        colcon_build(root, venv)
        (root / "install" / BUILD_STAMP).write_text(json.dumps({"inputs_sha256": inputs_digest}, indent=2) + "\n")
    if state != "ok" or not up_to_date:
        log(f"ready in {time.monotonic() - started:.1f} s")


def freeze(root: Path) -> None:
    """Print the locked transitive pins of the current venv (the requirements file's last section)."""
    venv = root / ".venv"
    code = (
        "import importlib.metadata as md\n"
        "for d in md.distributions():\n"
        "    if not str(d._path).endswith('.egg-info'):\n"
        "        print(d.metadata['Name'].lower().replace('_', '-') + '==' + d.version)\n"
    )
    out = subprocess.run([str(venv_python(venv)), "-c", code], capture_output=True, text=True, check=True).stdout
    direct = set()
    for raw in (root / "requirements.txt").read_text().split("# --- transitive")[0].splitlines():
        requirement = raw.split("#")[0].strip()
        if requirement:
            direct.add(requirement.split("[")[0].split("==")[0].lower().replace("_", "-"))
    for line in sorted(set(out.split())):
        if line.split("==")[0] not in direct | {"pip"}:
            print(line)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("verb", choices=["setup", "check", "freeze"])
    parser.add_argument("--python", default=sys.executable, help="the Python 3.12 interpreter for the venv")
    args = parser.parse_args(argv)
    try:
        if args.verb == "freeze":
            freeze(ROOT)
        else:
            # `check` is the quick path other verbs take; `setup` also proves the stack imports.
            setup(ROOT, args.python, probe=args.verb == "setup")
    except SetupError as error:
        log(f"error: {error}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
