"""The web server of ``rgb2dmp annotate``: one page and a small JSON API over an `Annotation`
(`rgb2dmp.diagrams.annotate.annotation`), every request's input checked.

Routes:
    GET  /                           the page (page/index.html, the run's token in it)
    GET  /draw.js                    its script (page/draw.js)
    GET  /api/state                  `Annotation.state`
    GET  /api/scenes/<i>/image.png   the current scene's image (scene index i)
    POST /api/submit                 {"scene": name, "path": [[x, y], ...]} (pixels)
                                     -> {"outcome": `Annotation.submit`'s, "state"}
    POST /api/skip                   {"scene": name} -> {"outcome", "state"}
    GET  /files/<path>               the tries' files under DIR/annotate (after images,
                                     Meshcat recordings)

Request checks, against the other pages open in the person's browser (a page of any site may
send a form or a "simple" fetch, one without a CORS preflight, to 127.0.0.1, and a site may
make its own DNS name resolve to 127.0.0.1, "DNS rebinding"):
    every request: the Host header must be ``127.0.0.1:PORT`` or ``localhost:PORT`` (PORT the
        one listened on; the bare names on port 80), else 403;
    every POST (each one changes the run): an Origin header, where sent, must be the server's
        own, ``http://`` + the Host, else 403; the Content-Type must be application/json, else
        415; the body must come with its Content-Length (not chunked), else 411; the
        TOKEN_HEADER header must hold the run's token, else 403. The token is a random secret
        made with the app (``app.config[TOKEN_CONFIG]``), written into the page and sent by
        draw.js, compared in constant time. Another site's page can neither read the page
        (the server sends no CORS headers) nor send that header or content type without a
        preflight, which the server refuses;
    GET /files/<path>: the path, symlinks resolved, must lie inside DIR/annotate, else 404.
Every response forbids framing by another page (X-Frame-Options, CSP frame-ancestors), so that
no page can lay the annotation page under its own buttons.

Refused input answers status 400 with ``{"error": one line}``, which the page shows: a body
that is not JSON, is nested deeper than the parser's recursion limit, holds an integer of over
MAX_INTEGER_DIGITS digits, NaN, Infinity or a number that overflows to it, is not an object,
repeats, lacks or adds a key, or names the scene by anything but a string of at most
MAX_SCENE_NAME_CHARS characters; a path that is not a list of [x, y] number pairs or that the
task refuses (`fit_drawn_path`, `fit_grasp_path`: among them a closed loop); a scene that is not
the current one or is already stored. A refused request answers 403, 411 or 415, an unknown
route or file 404, a wrong method 405, a body over MAX_BODY_BYTES 413, all in the same form.
Any other exception is a bug: its traceback goes to the server's stderr and the page gets
status 500 with one line naming it.

Threads: the HTTP server answers each request on a thread of its own; every call into the
Annotation runs on one worker thread (`OneThread`), one at a time: Drake's Meshcat answers only
the thread that made it, and a scene's tries are counted one request after another.
"""

from __future__ import annotations

import hmac
import json
import math
import os
import secrets
import socket
import sys
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from flask import Flask, Response, jsonify, request, send_file, send_from_directory
from werkzeug.exceptions import HTTPException, NotFound, RequestEntityTooLarge
from werkzeug.security import safe_join
from werkzeug.serving import BaseWSGIServer, make_server

from rgb2dmp.diagrams.annotate.annotation import Annotation
from rgb2dmp.diagrams.annotate.path_fit import MAX_PATH_POINTS
from rgb2dmp.system.errors import InputError

__all__ = [
    "HOST",
    "MAX_BODY_BYTES",
    "MAX_INTEGER_DIGITS",
    "MAX_SCENE_NAME_CHARS",
    "PAGE_DIR",
    "TOKEN_CONFIG",
    "TOKEN_HEADER",
    "make_annotate_app",
    "make_annotate_server",
    "OneThread",
    "parse_path",
    "parse_request_body",
]

HOST = "127.0.0.1"
"""The server listens on this machine's loopback only."""

PAGE_DIR = Path(__file__).resolve().parent / "page"
"""The page's files (no build step)."""

MAX_BODY_BYTES = 2_000_000
"""Largest request body (MAX_PATH_POINTS points of two floats take under 1 MB)."""

MAX_INTEGER_DIGITS = 20
"""Longest integer literal of a request body (a pixel coordinate has 3 digits)."""

MAX_SCENE_NAME_CHARS = 255
"""Longest scene name of a request (a name is a file name's stem)."""

TOKEN_HEADER = "X-Annotate-Token"
"""The request header of a POST that carries the run's token."""

TOKEN_CONFIG = "ANNOTATE_TOKEN"
"""The app's config key holding the run's token (`make_annotate_app`)."""

_TOKEN_PLACEHOLDER = "{{token}}"
"""Where the page (index.html) takes the run's token."""


class OneThread:
    """Runs calls one at a time on one thread of its own, the thread that owns the annotation's
    Drake objects (construct the annotation through it too)."""

    def __init__(self):
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="annotate")

    def __call__(self, function: Callable, *args):
        """``function(*args)`` on the worker thread; returns its value or raises its exception."""
        return self._executor.submit(function, *args).result()

    def shutdown(self) -> None:
        """Waits for the call in progress and stops the thread."""
        self._executor.shutdown(wait=True)


def _refuse_constant(name: str):
    raise InputError(f"the request body holds {name}; coordinates must be finite numbers")


def _finite_float(literal: str) -> float:
    value = float(literal)
    if not math.isfinite(value):
        raise InputError(
            f"the request body holds a number that overflows to {value} ({_cut(literal)}); "
            "coordinates must be finite numbers"
        )
    return value


def _short_integer(literal: str) -> int:
    digits = len(literal.lstrip("-"))
    if digits > MAX_INTEGER_DIGITS:
        raise InputError(
            f"the request body holds a {digits}-digit integer; at most {MAX_INTEGER_DIGITS} "
            "digits are taken (coordinates are pixels)"
        )
    return int(literal)


def _object(pairs: list[tuple[str, object]]) -> dict:
    body = {}
    for key, value in pairs:
        if key in body:
            raise InputError(f"the request body repeats key {_cut(repr(key))}")
        body[key] = value
    return body


def _cut(text: str, limit: int = 40) -> str:
    """`text` cut to `limit` characters (a value shown in a message)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def parse_request_body(data: bytes, keys: tuple[str, ...]) -> dict:
    """A request body: a JSON object with exactly `keys`, its "scene" a string of at most
    MAX_SCENE_NAME_CHARS characters.

    Raises:
        InputError: not UTF-8, not JSON (NaN, Infinity and numbers that overflow to it
            refused), nested deeper than the parser's recursion limit, an integer of over
            MAX_INTEGER_DIGITS digits, not an object, a repeated, missing or unknown key, a
            scene that is not such a string.
    """
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("the request body is not UTF-8 text") from None
    try:
        body = json.loads(
            text,
            parse_constant=_refuse_constant,
            parse_float=_finite_float,
            parse_int=_short_integer,
            object_pairs_hook=_object,
        )
    except json.JSONDecodeError as error:
        raise InputError(
            f"the request body is not valid JSON ({error.msg} at character {error.pos})"
        ) from None
    except RecursionError:
        raise InputError(
            "the request body is nested too deeply (a path is a list of [x, y] points)"
        ) from None
    if not isinstance(body, dict):
        raise InputError(f"the request body must be a JSON object; got {type(body).__name__}")
    missing = [k for k in keys if k not in body]
    if missing:
        raise InputError(f"the request body lacks key {missing[0]!r} (expected {list(keys)})")
    unknown = sorted(set(body) - set(keys))
    if unknown:
        raise InputError(
            f"the request body has unknown key {_cut(repr(unknown[0]))} (expected {list(keys)})"
        )
    scene = body["scene"]
    if not isinstance(scene, str) or len(scene) > MAX_SCENE_NAME_CHARS:
        raise InputError(
            f"scene must be a scene's name (a string of at most {MAX_SCENE_NAME_CHARS} "
            f"characters); got {_cut(repr(scene))}"
        )
    return body


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def parse_path(value) -> list[list[float]]:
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
        if not (isinstance(point, list) and len(point) == 2 and all(map(_is_number, point))):
            raise InputError(
                f"path point {i} must be [x, y], two numbers; got {_cut(json.dumps(point))}"
            )
    return [[float(x), float(y)] for x, y in value]


def _error(message: str, status: int) -> tuple[Response, int]:
    return jsonify({"error": " ".join(str(message).split())}), status


def _own_hosts(port: str) -> list[str]:
    """The Host headers that name this server on `port` (a browser leaves out port 80)."""
    hosts = [f"{name}:{port}" for name in (HOST, "localhost")]
    return hosts + [HOST, "localhost"] if port == "80" else hosts


def _refused_request(token: str) -> tuple[Response, int] | None:
    """The refusal of the request in progress by the checks of the module docstring, or None
    where it passes them."""
    own = _own_hosts(request.environ["SERVER_PORT"])
    host = request.headers.get("Host", "")
    if host.lower() not in own:
        return _error(
            f"refused: the request's Host {_cut(repr(host))} is not this server's "
            f"({' or '.join(own)}); open the URL the command printed",
            403,
        )
    if request.method in ("GET", "HEAD"):
        return None
    origin = request.headers.get("Origin")
    if origin is not None and origin.lower() != f"http://{host.lower()}":
        return _error(
            f"refused: {request.method} from another page (Origin {_cut(repr(origin))}); "
            f"only this server's page, http://{host}/, may change the run",
            403,
        )
    if request.mimetype != "application/json":
        return _error(
            f"refused: {request.method} body must be application/json; got "
            f"{_cut(repr(request.mimetype)) if request.mimetype else 'none'}",
            415,
        )
    if request.content_length is None:
        return _error(f"refused: {request.method} without its body's Content-Length (chunked)", 411)
    given = request.headers.get(TOKEN_HEADER, "")
    if not hmac.compare_digest(given.encode("utf-8", "surrogatepass"), token.encode("ascii")):
        problem = "lacks this run's token" if not given else "has a token other than this run's"
        return _error(
            f"refused: the request {problem} (header {TOKEN_HEADER}); reload the page (the "
            "server may have been restarted)",
            403,
        )
    return None


def _file_inside(root: Path, name: str) -> Path:
    """The file `name` (a relative path) inside folder `root`, symlinks resolved.

    Raises:
        NotFound: no such file, or one whose resolved path lies outside `root`.
    """
    joined = None if "\x00" in name else safe_join(str(root), name)
    if joined is None:
        raise NotFound()
    path = Path(os.path.realpath(joined))
    if not (path.is_relative_to(os.path.realpath(root)) and path.is_file()):
        raise NotFound()
    return path


def make_annotate_app(
    annotation: Annotation, run: OneThread, report: Callable[[str], None] | None = None
) -> Flask:
    """The Flask app of the page and its API, with the request checks of the module docstring.

    Args:
        annotation: the run's scenes; called only through `run`.
        run: the worker thread that owns `annotation`.
        report: called with one line per try or skip (e.g. print); None for silence.

    Returns:
        The app; ``app.config[TOKEN_CONFIG]`` is the run's token (new for each app), the one
        written into its page.
    """
    app = Flask(__name__, static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = MAX_BODY_BYTES
    token = secrets.token_urlsafe(32)
    app.config[TOKEN_CONFIG] = token
    page = (PAGE_DIR / "index.html").read_text(encoding="utf-8").replace(_TOKEN_PLACEHOLDER, token)

    def report_outcome(outcome: dict) -> None:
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
    def refused_input(error: InputError):
        return _error(str(error), 400)

    @app.errorhandler(RequestEntityTooLarge)
    def too_large(error: RequestEntityTooLarge):
        return _error(f"the request body is over {MAX_BODY_BYTES} bytes", 413)

    @app.errorhandler(HTTPException)
    def http_error(error: HTTPException):
        if isinstance(error, NotFound):
            return _error(f"nothing at {request.path}", 404)
        return _error(f"{error.code} {error.name}: {request.method} {request.path}", error.code)

    @app.errorhandler(Exception)
    def bug(error: Exception):
        traceback.print_exception(type(error), error, error.__traceback__, file=sys.stderr)
        first = str(error).splitlines()[0] if str(error) else ""
        return _error(
            f"internal error ({type(error).__name__}: {first}); the server's log has the traceback",
            500,
        )

    @app.before_request
    def check_request():
        return _refused_request(token)

    @app.after_request
    def headers(response: Response) -> Response:
        if request.path == "/" or request.path.startswith("/api/"):
            response.headers["Cache-Control"] = "no-store"
        response.headers["X-Frame-Options"] = "DENY"
        response.headers["Content-Security-Policy"] = "frame-ancestors 'none'"
        response.headers["X-Content-Type-Options"] = "nosniff"
        return response

    @app.get("/")
    def page_html():
        return Response(page, mimetype="text/html")

    @app.get("/draw.js")
    def script():
        return send_from_directory(PAGE_DIR, "draw.js")

    @app.get("/api/state")
    def state():
        return jsonify(run(annotation.state))

    @app.get("/api/scenes/<int:index>/image.png")
    def scene_image(index: int):
        return Response(run(annotation.image_png, index), mimetype="image/png")

    @app.post("/api/submit")
    def submit():
        body = parse_request_body(request.get_data(), ("scene", "path"))
        points = parse_path(body["path"])
        outcome = run(annotation.submit, body["scene"], points)
        report_outcome(outcome)
        return jsonify({"outcome": outcome, "state": run(annotation.state)})

    @app.post("/api/skip")
    def skip():
        body = parse_request_body(request.get_data(), ("scene",))
        outcome = run(annotation.skip, body["scene"])
        report_outcome(outcome)
        return jsonify({"outcome": outcome, "state": run(annotation.state)})

    @app.get("/files/<path:name>")
    def files(name: str):
        return send_file(_file_inside(annotation.files_dir, name))

    return app


def make_annotate_server(app: Flask, port: int) -> BaseWSGIServer:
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
