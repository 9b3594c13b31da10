"""Stopping a child process the lab's way: SIGINT to its process group, SIGKILL if it will not end."""

from __future__ import annotations

import os
import signal
import subprocess


def stop_group(popen: subprocess.Popen, timeout_s: float, kill_wait_s: float = 5.0) -> int | None:
    """SIGINT to the group led by ``popen`` (started with ``start_new_session``), SIGKILL after ``timeout_s``.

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
    return popen.returncode
