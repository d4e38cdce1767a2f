"""The probe's annotate-server cases (benchmarks/bad_inputs.py): `rgb2dmp annotate --images`
started on a free port and spoken to over raw HTTP."""

from __future__ import annotations

import http.client
import json
import re
import signal
import socket
import subprocess
import sys
import time

import cv2
import numpy as np
from probe_harness import Fixtures, cli_module, default_sigint


class Server:
    """`rgb2dmp annotate --images DIR --out OUT` on a free port, for the server cases."""

    def __init__(self, fx: Fixtures):
        images = fx.fresh("images")
        images.mkdir()
        cv2.imwrite(str(images / "a.png"), np.full((480, 640, 3), 200, np.uint8))
        cv2.imwrite(str(images / "b.png"), np.full((480, 640, 3), 100, np.uint8))
        self.out = fx.fresh("annotated")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        command = [
            sys.executable,
            "-c",
            f"import sys; from {cli_module()} import main; sys.exit(main())",
        ]
        self.process = subprocess.Popen(
            command
            + [
                "annotate",
                "--images",
                str(images),
                "--out",
                str(self.out),
                "--port",
                str(self.port),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=default_sigint,
        )
        deadline = time.time() + 90
        while time.time() < deadline:
            try:
                self.request("GET", "/api/state")
                break
            except OSError:
                time.sleep(0.5)
        page = self.request("GET", "/")[1].decode("utf-8", "replace")
        match = re.search(r'name="(?:csrf-)?token" content="([^"]+)"', page) or re.search(
            r'data-token="([^"]+)"', page
        )
        self.token = match.group(1) if match else None

    def request(self, method, path, body=None, headers=None, host=None):
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        headers = dict(headers or {})
        connection.putrequest(method, path, skip_host=True)
        connection.putheader("Host", host or f"127.0.0.1:{self.port}")
        for key, value in headers.items():
            connection.putheader(key, value)
        data = body.encode() if isinstance(body, str) else body
        connection.putheader("Content-Length", str(len(data or b"")))
        connection.endheaders(data)
        response = connection.getresponse()
        return response.status, response.read()

    def stored(self) -> int:
        return sum(1 for _ in self.out.rglob("demo.json"))

    def close(self):
        self.process.send_signal(signal.SIGINT)
        try:
            self.process.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()


RUNNING: Server | None = None


def running_server(fx: Fixtures) -> Server:
    global RUNNING
    if RUNNING is None:
        RUNNING = Server(fx)
    return RUNNING


def judge_http(status: int, stored_before: int, stored_after: int) -> tuple[str, str]:
    if stored_after != stored_before:
        return "silent", f"{status}: a sample was stored"
    if status >= 500:
        return "traceback", f"status {status}"
    if 400 <= status < 500:
        return "refused", f"status {status}"
    return "silent", f"status {status}"


def post_case(
    body: str,
    content_type: str,
    origin: str | None,
    token: bool,
    path: str = "/api/submit",
    host: str | None = None,
):
    def case(fx: Fixtures):
        server = running_server(fx)
        state = json.loads(server.request("GET", "/api/state")[1])
        scene = state.get("scene", {}).get("name") if isinstance(state.get("scene"), dict) else None
        scene = scene or state.get("current") or "a"
        headers = {"Content-Type": content_type}
        if origin is not None:
            headers["Origin"] = origin
        if token and server.token:
            headers["X-Annotate-Token"] = server.token
        before = server.stored()
        status, _ = server.request("POST", path, body.replace("SCENE", str(scene)), headers, host)
        return judge_http(status, before, server.stored())

    return case


DRAWN_PATH = '{"scene": "SCENE", "path": [[300, 200], [320, 150], [340, 90], [360, 60]]}'


def get_case(path: str, host: str):
    def case(fx: Fixtures):
        server = running_server(fx)
        status, _ = server.request("GET", path, host=host)
        return (
            ("refused", f"status {status}")
            if 400 <= status < 500
            else (
                ("traceback", f"status {status}")
                if status >= 500
                else ("silent", f"status {status}")
            )
        )

    return case


def symlink_case(fx: Fixtures):
    server = running_server(fx)
    link_dir = server.out / "annotate"
    link_dir.mkdir(parents=True, exist_ok=True)
    link = link_dir / "passwd"
    if not link.exists():
        link.symlink_to("/etc/passwd")
    status, body = server.request("GET", "/files/passwd")
    if status == 200 and b"root" in body:
        return "silent", "a file outside the output folder was served"
    return ("refused", f"status {status}") if status < 500 else ("traceback", f"status {status}")


def close_server() -> None:
    """Stops the server the server cases started, if any."""
    if RUNNING is not None:
        RUNNING.close()
