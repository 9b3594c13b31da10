"""racoon_common.processes: the heap (fix_mmap_threshold), stopping a group, and what a process uses."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from racoon_common.processes import cpu_seconds, open_files, resident_bytes, stop_group

# A child process (a fresh heap): a mapped block freed (glibc then raises its threshold), then 30 MB of
# 200-KB temporaries, each followed by a small block that outlives it, as the OBDH's period does.
PATTERN = textwrap.dedent("""
    import ctypes, ctypes.util, os, sys
    import numpy as np
    from racoon_common.processes import fix_mmap_threshold, resident_bytes
    if sys.argv[1] == "fixed":
        assert fix_mmap_threshold()
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    libc.malloc.restype = ctypes.c_void_p
    first = np.ones(40_000)
    del first
    before = resident_bytes(os.getpid())
    temporaries, kept = [], []
    for _ in range(150):
        temporaries.append(np.ones(25_000))
        kept.append(libc.malloc(2000))
    del temporaries
    print(resident_bytes(os.getpid()) - before)
""")


def retained_bytes(mode: str) -> int:
    done = subprocess.run([sys.executable, "-c", PATTERN, mode], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return int(done.stdout)


def test_freed_temporaries_leave_the_process_with_the_threshold_fixed() -> None:
    if retained_bytes("dynamic") < 10_000_000:
        pytest.skip("this C library does not keep freed temporaries behind a live small block")
    assert retained_bytes("fixed") < 2_000_000


# A leader that ends at SIGINT, and a helper it started that ignores SIGINT and outlives it (as
# Chromium's renderers do): the helper prints its pid, the leader then waits.
LEADER = textwrap.dedent("""
    import subprocess, sys, time
    helper = subprocess.Popen([sys.executable, "-c",
        "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); print('up', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    helper.stdout.readline()
    print(helper.pid, flush=True)
    time.sleep(60)
""")


def test_stopping_a_group_ends_the_helpers_that_outlive_its_leader() -> None:
    leader = subprocess.Popen([sys.executable, "-c", LEADER], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              text=True, start_new_session=True)  # fmt: skip
    helper = int(leader.stdout.readline())
    assert stop_group(leader, 5.0) is not None
    assert not running(helper)
    assert stop_group(leader, 5.0) == leader.returncode  # stopping it again is harmless


def running(pid: int) -> bool:
    """Alive and not a zombie (nobody may reap an orphan here)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


# A child that burns CPU, then holds two more files open and waits for its stdin to close.
BUSY = textwrap.dedent("""
    import sys, time
    end = time.process_time() + 0.5
    while time.process_time() < end:
        pass
    held = [open(sys.executable, "rb"), open(sys.executable, "rb")]
    print("ready", flush=True)
    sys.stdin.read()
""")


def test_what_a_process_uses_is_read_while_it_runs_and_none_once_it_is_gone() -> None:
    child = subprocess.Popen([sys.executable, "-c", BUSY], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"  # (its CPU spent, its files open)
    try:
        assert cpu_seconds(child.pid) >= 0.4  # (/proc counts in 10-ms ticks, user and system apart)
        assert resident_bytes(child.pid) > 1_000_000
        assert open_files(child.pid) >= 5  # stdin, stdout, stderr and the two files
    finally:
        child.stdin.close()
        child.wait(timeout=30)
    assert cpu_seconds(child.pid) is None and resident_bytes(child.pid) is None and open_files(child.pid) is None
