"""Child processes the lab's way: stopping one (SIGINT to its group, SIGKILL if it will not end),
what it uses (CPU time, resident memory, open file handles, by psutil), and how a
long-running node keeps its heap from creeping (``fix_mmap_threshold``)."""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import subprocess
import time

import psutil


def stop_group(popen: subprocess.Popen, timeout_s: float, kill_wait_s: float = 5.0) -> int | None:
    """SIGINT to the group led by ``popen`` (started with ``start_new_session``), SIGKILL after ``timeout_s``.

    Whatever is left in the group once the leader has ended (helpers that outlive it, such as
    Chromium's renderers) gets SIGKILL too, and is waited for up to ``kill_wait_s``.
    Returns the exit code (negative: the signal that ended it), None if it could not be reaped.
    """
    if popen.poll() is None:
        for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGKILL, kill_wait_s)):
            try:
                os.killpg(popen.pid, sig)
            except ProcessLookupError:
                break
            try:
                popen.wait(timeout=wait_s)
                break
            except subprocess.TimeoutExpired:
                continue
    deadline = time.monotonic() + kill_wait_s
    while time.monotonic() < deadline and _group_alive(popen.pid):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(popen.pid, signal.SIGKILL)
        time.sleep(0.02)
    return popen.returncode


GONE = (psutil.STATUS_ZOMBIE, psutil.STATUS_DEAD)  # a process in these states runs no more


def _group_alive(group: int) -> bool:
    """Whether a process of ``group`` still runs. Zombies do not count: where PID 1 does not reap
    orphans (this machine's init does not), a dead helper stays a zombie that signals cannot end."""
    for process in psutil.process_iter():
        with contextlib.suppress(psutil.Error, OSError):  # (gone meanwhile, or not ours to ask about)
            if os.getpgid(process.pid) == group and process.status() not in GONE:
                return True
    return False


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of ``pid`` so far, None once it is gone."""
    try:
        times = psutil.Process(pid).cpu_times()
    except psutil.Error:
        return None
    return times.user + times.system


def resident_bytes(pid: int) -> int | None:
    """Resident set size of ``pid``, None once it is gone (a zombie too: psutil reads its empty statm as 0)."""
    try:
        process = psutil.Process(pid)
        return None if process.status() in GONE else process.memory_info().rss
    except psutil.Error:
        return None


def open_files(pid: int) -> int | None:
    """How many file descriptors ``pid`` holds (sockets included), None once it is gone."""
    try:
        return psutil.Process(pid).num_fds()
    except psutil.Error:
        return None


M_MMAP_THRESHOLD = -3  # glibc's <malloc.h>
MMAP_THRESHOLD_BYTES = 128 * 1024  # glibc's default starting value


def fix_mmap_threshold(threshold_bytes: int = MMAP_THRESHOLD_BYTES) -> bool:
    """Serve every allocation of ``threshold_bytes`` or more by its own mmap, for the life of the process.

    Why: glibc raises its mmap threshold each time a mapped block is freed, up to 32 MiB, so that the
    OBDH's large per-period temporaries (prediction matrices, QP rows: 0.1–0.5 MB) soon come from the
    heap instead. A small block that outlives them pins the heap's top, which cannot then shrink: the
    OBDH's resident memory stepped up by 37 MiB in the soak and stayed (bench/soak.py). With the
    threshold fixed (mallopt(3): setting it turns the dynamic adjustment off) those blocks go back to
    the system when freed; the step time was the same. Returns False where there is no glibc.
    """
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        return bool(libc.mallopt(M_MMAP_THRESHOLD, threshold_bytes))
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
