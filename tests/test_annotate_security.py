"""The `rgb2dmp annotate` server against other web pages in the person's browser: POSTs without
the run's token, the JSON content type or the server's own Origin are refused (cross-site
forms and "simple" fetches), a Host header other than the server's is refused on every route
(DNS rebinding), /files serves nothing outside DIR/annotate through a symlink, and malformed
bodies and closed drawn loops answer one line. With the Flask test client, whose requests come
to "localhost" on port 80, and a real server on a free port; --images scenes, nothing
simulated. A real browser's cross-origin page is tests/test_annotate_browser.py."""

import http.client
import json
import re
import threading

import cv2
import numpy as np
import pytest

from rgb2dmp.diagrams.annotate.images import ImageAnnotation
from rgb2dmp.diagrams.annotate.server import (
    TOKEN_CONFIG,
    TOKEN_HEADER,
    OneThread,
    make_annotate_app,
    make_annotate_server,
)

DRAWN = [[150.0, 320.0], [200.0, 260.0], [330.0, 225.0]]
"""A path the --images mode stores."""

SUBMIT = json.dumps({"scene": "a", "path": DRAWN})
"""A submit of DRAWN for the first scene, as JSON."""


@pytest.fixture
def app(tmp_path):
    """The app of an --images annotation of two grey PNGs (a.png, b.png) into tmp_path/data:
    scene "a" is current, nothing is stored."""
    folder = tmp_path / "images"
    folder.mkdir()
    for name, grey in (("a", 60), ("b", 120)):
        cv2.imwrite(str(folder / f"{name}.png"), np.full((480, 640, 3), grey, np.uint8))
    run = OneThread()
    annotation = run(ImageAnnotation, folder, tmp_path / "data", "train")
    yield make_annotate_app(annotation, run)
    run.shutdown()


def _Token(app) -> dict:
    return {TOKEN_HEADER: app.config[TOKEN_CONFIG]}


def _AssertUnchanged(app, tmp_path) -> None:
    """Nothing stored or skipped: scene "a" is current, with no tries."""
    state = app.test_client().get("/api/state").get_json()
    assert state["scene"]["name"] == "a" and state["scene"]["tries"] == 0
    assert state["progress"] == {"total": 2, "stored": 0, "skipped": 0, "left": 2, "tries": 0}
    assert not any((tmp_path / "data" / "train").iterdir())
    assert not (tmp_path / "data" / "annotate" / "train" / "a").exists()


def _AssertRefused(reply, status: int, message: str) -> None:
    error = reply.get_json()["error"]
    assert reply.status_code == status, error
    assert message in error and "\n" not in error and "Traceback" not in error


def test_cross_origin_text_plain_submit_is_refused(app, tmp_path):
    client = app.test_client()
    attacker = {"Origin": "http://attacker.example"}
    reply = client.post("/api/submit", data=SUBMIT, content_type="text/plain", headers=attacker)
    _AssertRefused(reply, 403, "refused: POST from another page (Origin 'http://attacker")
    # Not even with the token and the JSON type (which another site's page cannot send).
    reply = client.post(
        "/api/submit",
        data=SUBMIT,
        content_type="application/json",
        headers={**attacker, **_Token(app)},
    )
    _AssertRefused(reply, 403, "only this server's page, http://localhost/, may change the run")
    # Another port of this machine is another origin.
    reply = client.post(
        "/api/submit",
        data=SUBMIT,
        content_type="application/json",
        headers={"Origin": "http://localhost:8000", **_Token(app)},
    )
    _AssertRefused(reply, 403, "(Origin 'http://localhost:8000')")
    _AssertUnchanged(app, tmp_path)


def test_null_origin_form_post_is_refused(app, tmp_path):
    form = {"scene": "a", "path": json.dumps(DRAWN)}
    reply = app.test_client().post("/api/submit", data=form, headers={"Origin": "null"})
    _AssertRefused(reply, 403, "(Origin 'null')")
    _AssertUnchanged(app, tmp_path)


def test_cross_site_skip_is_refused(app, tmp_path):
    client = app.test_client()
    reply = client.post(
        "/api/skip",
        data='{"scene": "a"}',
        content_type="text/plain",
        headers={"Origin": "http://attacker.example"},
    )
    _AssertRefused(reply, 403, "from another page")
    reply = client.post(
        "/api/skip", data="scene=a", content_type="application/x-www-form-urlencoded"
    )
    _AssertRefused(reply, 415, "POST body must be application/json; got 'application/x-www-form-")
    _AssertUnchanged(app, tmp_path)


def test_post_without_the_run_s_token_is_refused(app, tmp_path):
    client = app.test_client()
    other_run = make_annotate_app(None, None).config[TOKEN_CONFIG]  # another run's page
    assert other_run != app.config[TOKEN_CONFIG]
    for headers, what in (
        ({}, "lacks this run's token"),
        ({TOKEN_HEADER: ""}, "lacks this run's token"),
        ({TOKEN_HEADER: other_run}, "has a token other than this run's"),
        ({TOKEN_HEADER: app.config[TOKEN_CONFIG][:-1]}, "has a token other than this run's"),
        ({TOKEN_HEADER: "é" * 43}, "has a token other than this run's"),
    ):
        for url, body in (("/api/submit", SUBMIT), ("/api/skip", '{"scene": "a"}')):
            reply = client.post(url, data=body, content_type="application/json", headers=headers)
            _AssertRefused(
                reply,
                403,
                f"refused: the request {what} (header {TOKEN_HEADER}); reload the page",
            )
    _AssertUnchanged(app, tmp_path)


def test_post_that_is_not_json_is_refused_even_with_the_token(app, tmp_path):
    client = app.test_client()
    for content_type in ("text/plain", "multipart/form-data; boundary=x", None):
        reply = client.post(
            "/api/submit", data=SUBMIT, content_type=content_type, headers=_Token(app)
        )
        _AssertRefused(reply, 415, "POST body must be application/json")
    _AssertUnchanged(app, tmp_path)


def test_the_page_s_own_post_passes_the_checks(app, tmp_path):
    client = app.test_client()
    page = client.get("/").get_data(as_text=True)
    token = re.search(r'<meta name="csrf-token" content="([^"]+)">', page).group(1)
    assert token == app.config[TOKEN_CONFIG] and len(token) >= 43
    assert "X-Annotate-Token" in client.get("/draw.js").get_data(as_text=True)
    reply = client.post(
        "/api/submit",
        data=SUBMIT,
        content_type="application/json; charset=utf-8",
        headers={TOKEN_HEADER: token, "Origin": "http://localhost"},
    )
    assert reply.status_code == 200, reply.get_json()
    assert reply.get_json()["state"]["scene"]["name"] == "b"


def test_responses_forbid_framing_and_the_page_is_not_cached(app):
    client = app.test_client()
    for url in ("/", "/draw.js", "/api/state", "/no/such/page"):
        reply = client.get(url)
        assert reply.headers["X-Frame-Options"] == "DENY"
        assert reply.headers["Content-Security-Policy"] == "frame-ancestors 'none'"
    assert client.get("/").headers["Cache-Control"] == "no-store"


def test_another_host_is_refused_on_every_route(app, tmp_path):
    client = app.test_client()
    assert client.post("/api/skip", json={"scene": "a"}, headers=_Token(app)).status_code == 200
    tries = "/files/train/a/tries.json"
    assert client.get(tries).status_code == 200
    routes = ["/", "/draw.js", "/api/state", "/api/scenes/1/image.png", tries, "/no/such/page"]
    for host in ("attacker.example", "attacker.example:80", "localhost:8765", "127.0.0.2", ""):
        for url in routes:
            reply = client.get(url, headers={"Host": host})
            _AssertRefused(reply, 403, f"refused: the request's Host {host!r} is not this server's")
            assert str(tmp_path) not in reply.get_data(as_text=True)
        reply = client.post("/api/skip", json={"scene": "b"}, headers={"Host": host, **_Token(app)})
        _AssertRefused(reply, 403, "(127.0.0.1:80 or localhost:80 or 127.0.0.1 or localhost)")
    state = client.get("/api/state", headers={"Host": "LOCALHOST"}).get_json()
    assert state["scene"]["name"] == "b" and state["progress"]["skipped"] == 1


def _Request(port: int, method: str, url: str, headers: dict, body: str | None = None):
    """(status, reply JSON or None) of one request to 127.0.0.1:`port` with exactly `headers`."""
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        connection.putrequest(method, url, skip_host=True, skip_accept_encoding=True)
        for name, value in headers.items():
            connection.putheader(name, value)
        data = None if body is None else body.encode()
        if data is not None:
            connection.putheader("Content-Length", str(len(data)))
        connection.endheaders(data)
        reply = connection.getresponse()
        content = reply.read()
        is_json = reply.getheader("Content-Type", "").startswith("application/json")
        return reply.status, json.loads(content) if is_json else None
    finally:
        connection.close()


def test_real_server_checks_the_host_and_the_origin_against_its_port(app, tmp_path):
    server = make_annotate_server(app, 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    port = server.port
    try:
        for host in (f"127.0.0.1:{port}", f"localhost:{port}"):
            assert _Request(port, "GET", "/api/state", {"Host": host})[0] == 200
        for host in (f"attacker.example:{port}", f"127.0.0.1:{port + 1}", "127.0.0.1"):
            status, reply = _Request(port, "GET", "/api/state", {"Host": host})
            assert status == 403 and str(tmp_path) not in reply["error"]
            assert f"(127.0.0.1:{port} or localhost:{port})" in reply["error"]
        status, _ = _Request(port, "GET", "/api/state", {})  # no Host at all
        assert status == 403
        json_post = {"Content-Type": "application/json", **_Token(app)}
        for host, origin in (
            (f"attacker.example:{port}", f"http://attacker.example:{port}"),  # rebound DNS
            (f"127.0.0.1:{port}", f"http://localhost:{port}"),
            (f"127.0.0.1:{port}", f"https://127.0.0.1:{port}"),
        ):
            headers = {"Host": host, "Origin": origin, **json_post}
            assert _Request(port, "POST", "/api/submit", headers, SUBMIT)[0] == 403
        own = {"Host": f"127.0.0.1:{port}", "Origin": f"http://127.0.0.1:{port}", **json_post}
        # A chunked body has no Content-Length (werkzeug's server would cut it at
        # MAX_BODY_BYTES without a word).
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        connection.request("POST", "/api/submit", body=iter([SUBMIT.encode()]), headers=own)
        reply = connection.getresponse()
        assert reply.status == 411 and b"without its body's Content-Length" in reply.read()
        connection.close()
        _AssertUnchanged(app, tmp_path)
        status, reply = _Request(port, "POST", "/api/submit", own, SUBMIT)
        assert status == 200 and reply["outcome"]["stored_as"] == "train/a"
    finally:
        server.shutdown()
        server.server_close()


def test_files_are_served_only_from_inside_the_output_folder(app, tmp_path):
    client = app.test_client()
    assert client.post("/api/skip", json={"scene": "a"}, headers=_Token(app)).status_code == 200
    files = tmp_path / "data" / "annotate"
    secret = tmp_path / "secret.txt"
    secret.write_text("not for the web", "utf-8")
    (files / "secret_link.txt").symlink_to(secret)
    (files / "outside_dir").symlink_to(tmp_path)
    (files / "passwd").symlink_to("/etc/passwd")
    (files / "loop").symlink_to(files / "loop")
    (files / "inside_link.json").symlink_to(files / "train" / "a" / "tries.json")
    for url in (
        "/files/secret_link.txt",
        "/files/outside_dir/secret.txt",
        "/files/passwd",
        "/files/loop",
        "/files/../secret.txt",
        "/files/%2e%2e/secret.txt",
        "/files/train/a%00/tries.json",
        "/files/train",
    ):
        reply = client.get(url)
        _AssertRefused(reply, 404, "nothing at /files/")
        assert b"not for the web" not in reply.data and b"root:" not in reply.data
    inside = client.get("/files/inside_link.json")
    assert inside.status_code == 200 and inside.get_json()["skipped"] is True


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (b"[" * 100_000 + b"]" * 100_000, "the request body is nested too deeply"),
        (b'{"scene": "a", "path": [[1, 1' + b"0" * 4999 + b"]]}", "holds a 5000-digit integer"),
        (b'{"scene": "a", "path": [[1, -' + b"9" * 5000 + b".5]]}", "overflows to -inf"),
        (b'{"scene": "a", "path": [[NaN, 1], [2, 3]]}', "holds NaN"),
        (b'{"scene": "a", "path": [[Infinity, 1], [2, 3]]}', "holds Infinity"),
        (b"[1, 2]", "must be a JSON object; got list"),
        (b"null", "must be a JSON object; got NoneType"),
        (b'{"scene": "a", "path": "x"}', "path must be a list of [x, y] points; got str"),
        (b'{"scene": "a", "path": [[1, true], [2, 3]]}', "path point 0 must be [x, y]"),
        (b'{"scene": {"a": 1}, "path": []}', "scene must be a scene's name"),
        (b'{"scene": "a", "path": [], "scene": "a"}', "repeats key 'scene'"),
    ],
)
def test_malformed_bodies_answer_400_with_one_line(app, tmp_path, body, message):
    reply = app.test_client().post(
        "/api/submit", data=body, content_type="application/json", headers=_Token(app)
    )
    _AssertRefused(reply, 400, message)
    assert len(reply.get_json()["error"]) < 200
    _AssertUnchanged(app, tmp_path)


@pytest.mark.parametrize(
    "path",
    [
        [[320 + 50 * np.cos(a), 240 + 50 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 40)],
        [[300.0, 200.0], [400.0, 200.0], [400.0, 300.0], [303.0, 204.0]],
    ],
)
def test_closed_drawn_loop_is_refused(app, tmp_path, path):
    reply = app.test_client().post(
        "/api/submit", json={"scene": "a", "path": path}, headers=_Token(app)
    )
    _AssertRefused(reply, 400, "px apart: a closed loop gives no goal or direction")
    _AssertUnchanged(app, tmp_path)
