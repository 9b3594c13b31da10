"""``web_check``: open the served Rerun web viewer in a real browser, as a remote operator would, and keep
a screenshot.

Headless Chromium (the Debian package; installed with apt-get on first use when run as root) loads
``http://HOST:web_port/?url=<the dashboard's gRPC URL>``, renders with its software rasteriser
(SwiftShader: there is no GPU here), and after ``--wait-s`` seconds the page is captured over the
DevTools protocol. The check then looks for the scene in the picture: pixels of the servicer bus's
gold foil and of the target's blue solar panels (``dashboard.COLOURS``). Exit 0: the scene is
shown; 1: it is not (the screenshot is kept either way); 2: no browser, or it failed.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np

from racoon_common.processes import stop_group

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
EXIT_NOT_SHOWN, EXIT_NO_BROWSER = 1, 2


def find_browser(install: bool = True) -> str:
    """A headless-capable Chromium: on PATH, or apt-get installed (root only) on first use."""
    for name in BROWSERS:
        if path := shutil.which(name):
            return path
    if install and os.geteuid() == 0 and shutil.which("apt-get"):
        print("web_check: installing chromium from the Debian packages (first use)...", flush=True)
        result = subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], capture_output=True, text=True,
                                env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})  # fmt: skip
        if result.returncode == 0 and (path := shutil.which("chromium")):
            return path
        raise RuntimeError(f"apt-get install chromium failed: {result.stderr.strip().splitlines()[-1:]}")
    raise RuntimeError("no Chromium found; install it (apt-get install chromium) or run as root to let web_check")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def viewer_url(web_port: int, grpc_url: str) -> str:
    return f"http://127.0.0.1:{web_port}/?url={urllib.parse.quote(grpc_url, safe='')}"


def screenshot(browser: str, url: str, out: Path, wait_s: float, size: tuple[int, int] = (1600, 900)) -> None:
    """Load ``url`` in headless Chromium, wait ``wait_s`` (the viewer is ~30 MB of wasm), save a PNG."""
    from websockets.sync.client import connect  # noqa: PLC0415 (only this command needs it)

    port = free_port()
    # Chromium's helpers (renderer, GPU, crash handler) can outlive its main process for a moment and
    # still write the profile: it runs in a process group of its own, and the whole group is ended.
    with tempfile.TemporaryDirectory(prefix="racoon-chromium-", ignore_cleanup_errors=True) as profile:
        command = [browser, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                   f"--window-size={size[0]},{size[1]}", f"--remote-debugging-port={port}",
                   f"--user-data-dir={profile}", url]  # fmt: skip
        process = subprocess.Popen(
            command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        try:
            page = _page_socket(port, deadline=time.monotonic() + 30.0)
            time.sleep(wait_s)
            with connect(page, max_size=None, open_timeout=10) as session:
                session.send(json.dumps({"id": 1, "method": "Page.captureScreenshot", "params": {"format": "png"}}))
                while (reply := json.loads(session.recv(timeout=30))).get("id") != 1:
                    pass
            if "error" in reply:
                raise RuntimeError(f"Chromium refused the screenshot: {reply['error']}")
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(base64.b64decode(reply["result"]["data"]))
        finally:
            stop_group(process, 10.0)


def _page_socket(port: int, deadline: float) -> str:
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=2) as answer:
                pages = [p for p in json.load(answer) if p.get("type") == "page"]
            if pages:
                return str(pages[0]["webSocketDebuggerUrl"])
        except OSError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError("Chromium's DevTools endpoint did not come up within 30 s")
        time.sleep(0.2)


def scene_pixels(png: Path) -> dict[str, int]:
    """Pixels of the servicer bus's gold and of the target panels' blue, however the viewer shades them."""
    import matplotlib.image  # noqa: PLC0415

    rgb = matplotlib.image.imread(str(png))[..., :3] * 255.0
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    gold = (r > 120) & (g > 0.6 * r) & (g < 0.95 * r) & (b < 0.45 * r)
    blue = (b > 90) & (b > 1.8 * r) & (b > 1.3 * g)
    return {"servicer_bus": int(np.count_nonzero(gold)), "target_panels": int(np.count_nonzero(blue))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--web-port", type=int, default=9090)
    parser.add_argument("--grpc-url", default="rerun+http://127.0.0.1:9876/proxy")
    parser.add_argument("--out", type=Path, required=True, help="the screenshot (PNG)")
    parser.add_argument("--wait-s", type=float, default=25.0, help="seconds to let the viewer load and render")
    parser.add_argument("--min-pixels", type=int, default=500)
    args = parser.parse_args(argv)
    try:
        browser = find_browser()
        screenshot(browser, viewer_url(args.web_port, args.grpc_url), args.out, args.wait_s)
    except RuntimeError as error:
        print(f"web_check: {error}", file=sys.stderr)
        return EXIT_NO_BROWSER
    counts = scene_pixels(args.out)
    shown = all(count >= args.min_pixels for count in counts.values())
    print(json.dumps({"screenshot": str(args.out), "pixels": counts, "scene_shown": shown}))
    return 0 if shown else EXIT_NOT_SHOWN
