"""Headless Chromium driven over the DevTools protocol on a pipe (no websocket library).

``with Chromium() as c: c.open(url); png = c.screenshot()`` and ``c.requests`` (every URL
the page asked for) and ``c.console`` (console messages). Chromium runs with background
networking off and every host name but 127.0.0.1 unresolvable, so a page cannot reach
anything outside this host; the requests it tried are still listed.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time


def chromium_binary() -> str | None:
    real = "/usr/lib/chromium/chromium"  # Debian: /usr/bin/chromium is a wrapper script
    if os.access(real, os.X_OK):
        return real
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


class Chromium:
    def __init__(self, width: int = 1280, height: int = 800) -> None:
        binary = chromium_binary()
        if binary is None:
            raise FileNotFoundError("chromium not found")
        self._profile = tempfile.mkdtemp(prefix="amb_chromium_")
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def fds() -> None:  # CDP pipe: the browser reads fd 3 and writes fd 4
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        self.proc = subprocess.Popen(
            [binary, "--headless=new", "--no-sandbox", "--disable-gpu",
             "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
             "--disable-background-networking", "--disable-component-update",
             "--no-first-run", "--disable-default-apps", "--disable-sync",
             "--metrics-recording-only", "--no-pings",
             "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1",
             f"--window-size={width},{height}", f"--user-data-dir={self._profile}",
             "--remote-debugging-pipe", "about:blank"],
            # the pipe ends are dup2-ed onto 3 and 4 before close_fds runs: keep those
            pass_fds=(3, 4, to_child_r, from_child_w), preexec_fn=fds,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_child_r)
        os.close(from_child_w)
        self._id = 0
        self._buf = b""
        self.requests: list[str] = []
        self.console: list[str] = []
        self.session: str | None = None
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", targetId=page["targetId"],
                                 flatten=True)["sessionId"]
        for domain in ("Page", "Network", "Runtime", "Log"):
            self.call(f"{domain}.enable")

    # ------------------------------------------------------------------ protocol
    def _read_message(self, timeout: float) -> dict:
        import select

        deadline = time.monotonic() + timeout
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_child], [], [], left)[0]:
                raise TimeoutError("no answer from chromium")
            chunk = os.read(self._from_child, 1 << 20)
            if not chunk:
                raise ConnectionError("chromium closed the pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def _event(self, msg: dict) -> None:
        method, params = msg.get("method"), msg.get("params", {})
        if method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"])
        elif method == "Runtime.consoleAPICalled":
            self.console.append(" ".join(str(a.get("value", a.get("description", "")))
                                         for a in params.get("args", [])))
        elif method == "Log.entryAdded":
            self.console.append(params["entry"].get("text", ""))

    def call(self, method: str, timeout: float = 30.0, **params) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self.session is not None:
            msg["sessionId"] = self.session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        while True:
            answer = self._read_message(timeout)
            if answer.get("id") == self._id:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error']}")
                return answer.get("result", {})
            self._event(answer)

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds``."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                self._event(self._read_message(left))
            except TimeoutError:
                return

    # ------------------------------------------------------------------ use
    def open(self, url: str) -> None:
        self.call("Page.navigate", url=url)

    def screenshot(self, timeout: float = 180.0) -> bytes:
        """A PNG of the page (software rendering on a loaded machine can take a while)."""
        return base64.b64decode(self.call("Page.captureScreenshot", timeout=timeout,
                                          format="png")["data"])

    def close(self) -> None:
        try:
            self.proc.terminate()
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        for fd in (self._to_child, self._from_child):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
