"""The web server of ``rgb2dmp annotate``: one page and a small JSON API over an `Annotation`
(`rgb2dmp.diagrams.annotate_scenes`), every request's input checked.

Routes:
    GET  /                           the page (annotate_page/index.html)
    GET  /draw.js                    its script (annotate_page/draw.js)
    GET  /api/state                  `Annotation.State`
    GET  /api/scenes/<i>/image.png   the current scene's image (scene index i)
    POST /api/submit                 {"scene": name, "path": [[x, y], ...]} (pixels)
                                     -> {"outcome": `Annotation.Submit`'s, "state"}
    POST /api/skip                   {"scene": name} -> {"outcome", "state"}
    GET  /files/<path>               the tries' files under DIR/annotate (after images,
                                     Meshcat recordings)

Refused input (malformed JSON, a missing or unknown key, a path that is not a list of [x, y]
number pairs, a path the task refuses (`FitDrawnPath`, `FitGraspPath`), a scene that is not
the current one or is already stored) answers status 400 with ``{"error": one line}``, which
the page shows; an unknown route or file 404, a wrong method 405, a body over MAX_BODY_BYTES
413, all in the same form. Any other exception is a bug: its traceback goes to the server's
stderr and the page gets status 500 with one line naming it.

Threads: the HTTP server answers each request on a thread of its own; every call into the
Annotation runs on one worker thread (`OneThread`), one at a time: Drake's Meshcat answers only
the thread that made it, and a scene's tries are counted one request after another.
"""

from __future__ import annotations

import json
import socket
import sys
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from flask import Flask, Response, jsonify, request, send_from_directory
from werkzeug.exceptions import HTTPException, NotFound, RequestEntityTooLarge
from werkzeug.serving import BaseWSGIServer, make_server

from rgb2dmp.diagrams.annotate_scenes import MAX_PATH_POINTS, Annotation
from rgb2dmp.system.errors import InputError

__all__ = [
    "HOST",
    "MAX_BODY_BYTES",
    "PAGE_DIR",
    "MakeAnnotateApp",
    "MakeServer",
    "OneThread",
    "ParsePath",
    "ParseRequestBody",
]

HOST = "127.0.0.1"
"""The server listens on this machine's loopback only."""

PAGE_DIR = Path(__file__).resolve().parent / "annotate_page"
"""The page's files (no build step)."""

MAX_BODY_BYTES = 2_000_000
"""Largest request body (MAX_PATH_POINTS points of two floats take under 1 MB)."""


class OneThread:
    """Runs calls one at a time on one thread of its own, the thread that owns the annotation's
    Drake objects (construct the annotation through it too)."""

    def __init__(self):
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="annotate")

    def __call__(self, function: Callable, *args):
        """``function(*args)`` on the worker thread; returns its value or raises its exception."""
        return self._executor.submit(function, *args).result()

    def Shutdown(self) -> None:
        """Waits for the call in progress and stops the thread."""
        self._executor.shutdown(wait=True)


def _RefuseConstant(name: str):
    raise InputError(f"the request body holds {name}; coordinates must be finite numbers")


def ParseRequestBody(data: bytes, keys: tuple[str, ...]) -> dict:
    """A request body: a JSON object with exactly `keys`, its "scene" a string.

    Raises:
        InputError: not UTF-8, not JSON (NaN and Infinity refused), not an object, a missing
            or unknown key, a scene that is not a string.
    """
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("the request body is not UTF-8 text") from None
    try:
        body = json.loads(text, parse_constant=_RefuseConstant)
    except json.JSONDecodeError as error:
        raise InputError(
            f"the request body is not valid JSON ({error.msg} at character {error.pos})"
        ) from None
    if not isinstance(body, dict):
        raise InputError(f"the request body must be a JSON object; got {type(body).__name__}")
    missing = [k for k in keys if k not in body]
    if missing:
        raise InputError(f"the request body lacks key {missing[0]!r} (expected {list(keys)})")
    unknown = sorted(set(body) - set(keys))
    if unknown:
        raise InputError(f"the request body has unknown key {unknown[0]!r} (expected {list(keys)})")
    if not isinstance(body["scene"], str):
        raise InputError(f"scene must be a scene's name (a string); got {body['scene']!r}")
    return body


def _IsNumber(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def ParsePath(value) -> list[list[float]]:
    """A request's "path": a list of [x, y] pairs of numbers (pixels).

    Raises:
        InputError: not a list, more than MAX_PATH_POINTS points, or a point that is not two
            numbers.
    """
    if not isinstance(value, list):
        raise InputError(f"path must be a list of [x, y] points; got {type(value).__name__}")
    if len(value) > MAX_PATH_POINTS:
        raise InputError(f"path has {len(value)} points; at most {MAX_PATH_POINTS} are taken")
    for i, point in enumerate(value):
        if not (isinstance(point, list) and len(point) == 2 and all(map(_IsNumber, point))):
            shown = json.dumps(point)
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            raise InputError(f"path point {i} must be [x, y], two numbers; got {shown}")
    return [[float(x), float(y)] for x, y in value]


def _Error(message: str, status: int) -> tuple[Response, int]:
    return jsonify({"error": " ".join(str(message).split())}), status


def MakeAnnotateApp(
    annotation: Annotation, run: OneThread, report: Callable[[str], None] | None = None
) -> Flask:
    """The Flask app of the page and its API (see the module docstring).

    Args:
        annotation: the run's scenes; called only through `run`.
        run: the worker thread that owns `annotation`.
        report: called with one line per try or skip (e.g. print); None for silence.
    """
    app = Flask(__name__, static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = MAX_BODY_BYTES

    def Report(outcome: dict) -> None:
        if report is None:
            return
        if outcome.get("skipped"):
            report(f"{outcome['label']}: skipped")
            return
        line = f"{outcome['label']}: try {outcome['try']}"
        if "result" in outcome:
            line += f", {outcome['result']}"
        stored = outcome["stored_as"]
        line += f", stored as {stored}" if stored else ", not kept"
        report(f"{line} ({outcome['seconds']:.1f} s)")

    @app.errorhandler(InputError)
    def RefusedInput(error: InputError):
        return _Error(str(error), 400)

    @app.errorhandler(RequestEntityTooLarge)
    def TooLarge(error: RequestEntityTooLarge):
        return _Error(f"the request body is over {MAX_BODY_BYTES} bytes", 413)

    @app.errorhandler(HTTPException)
    def HttpError(error: HTTPException):
        if isinstance(error, NotFound):
            return _Error(f"nothing at {request.path}", 404)
        return _Error(f"{error.code} {error.name}: {request.method} {request.path}", error.code)

    @app.errorhandler(Exception)
    def Bug(error: Exception):
        traceback.print_exception(type(error), error, error.__traceback__, file=sys.stderr)
        first = str(error).splitlines()[0] if str(error) else ""
        return _Error(
            f"internal error ({type(error).__name__}: {first}); the server's log has the traceback",
            500,
        )

    @app.after_request
    def NoStore(response: Response) -> Response:
        if request.path.startswith("/api/"):
            response.headers["Cache-Control"] = "no-store"
        return response

    @app.get("/")
    def Page():
        return send_from_directory(PAGE_DIR, "index.html")

    @app.get("/draw.js")
    def Script():
        return send_from_directory(PAGE_DIR, "draw.js")

    @app.get("/api/state")
    def State():
        return jsonify(run(annotation.State))

    @app.get("/api/scenes/<int:index>/image.png")
    def SceneImage(index: int):
        return Response(run(annotation.ImagePng, index), mimetype="image/png")

    @app.post("/api/submit")
    def Submit():
        body = ParseRequestBody(request.get_data(), ("scene", "path"))
        points = ParsePath(body["path"])
        outcome = run(annotation.Submit, body["scene"], points)
        Report(outcome)
        return jsonify({"outcome": outcome, "state": run(annotation.State)})

    @app.post("/api/skip")
    def Skip():
        body = ParseRequestBody(request.get_data(), ("scene",))
        outcome = run(annotation.Skip, body["scene"])
        Report(outcome)
        return jsonify({"outcome": outcome, "state": run(annotation.State)})

    @app.get("/files/<path:name>")
    def Files(name: str):
        return send_from_directory(annotation.files_dir, name)

    return app


def MakeServer(app: Flask, port: int) -> BaseWSGIServer:
    """A threaded HTTP server of `app` on HOST:`port` (0: a free port; the server's
    ``port`` tells which); start it with ``serve_forever()``.

    Raises:
        InputError: a port out of range or one that cannot be listened on.
    """
    if not 0 <= port <= 65535:
        raise InputError(f"--port must be in [0, 65535]; got {port}")
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind((HOST, port))
        listener.listen(128)
    except OSError as error:
        listener.close()
        raise InputError(
            f"--port {port}: cannot listen on {HOST} ({error.strerror or error}); give another "
            "port, or 0 for a free one"
        ) from None
    # The server listens on its own copy of the socket.
    server = make_server(HOST, listener.getsockname()[1], app, threaded=True, fd=listener.fileno())
    listener.close()
    return server
