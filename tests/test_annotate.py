"""`rgb2dmp annotate` without a browser: the drawn path's checks and fit, the server's request
validation, the --images mode's storing, skipping and resuming, and the command's refusals.
The server's refusals of requests from other pages are tests/test_annotate_security.py."""

import socket

import cv2
import numpy as np
import pytest
from helpers import refused_line
from werkzeug.serving import BaseWSGIServer

from rgb2dmp.diagrams.annotate.images import ImageAnnotation
from rgb2dmp.diagrams.annotate.path_fit import (
    MAX_PATH_POINTS,
    MIN_CHORD_PX,
    MIN_DRAWN_CHORD_PX,
    N_KERNELS,
    N_PATH_POINTS,
    fit_drawn_path,
)
from rgb2dmp.diagrams.annotate.server import (
    TOKEN_CONFIG,
    OneThread,
    make_annotate_app,
    make_annotate_server,
    parse_path,
    parse_request_body,
)
from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.unveil import episode as unveil
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import load_sample

CURVE = [[100.0, 300.0], [101.0, 299.0], [102.0, 298.5], [180.0, 250.0], [260.0, 240.0]]
"""A drawn path with its points bunched at the start, as a slow start of a stroke gives."""

CIRCLE = [[320 + 50 * np.cos(a), 240 + 50 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 60)]
"""A closed path: it ends where it starts."""

NEARLY_CLOSED = CIRCLE[:-1] + [[370.0, 238.0]]
"""A loop that ends 2 px from its start (its fitted ends 2.6 px apart)."""


def _WiggleAtTheEnd() -> list:
    """A path drawn along +x to 12 px from its start (400 points) that swings +-50 px along x
    over its last fifth: its fitted end comes back to 0.13 px from its fitted start."""
    t = np.linspace(0, 1, 400)
    swing = np.sin(2 * np.pi * 10 * t - np.pi / 2) * np.sin(np.pi * (t - 0.8) / 0.2) * (t > 0.8)
    return np.c_[100 + 12 * t + 50 * swing, np.full_like(t, 240.0)].tolist()


def _PageClient(app):
    """A test client of `app` that sends the run's token with each request, as the page does."""
    client = app.test_client()
    client.environ_base["HTTP_X_ANNOTATE_TOKEN"] = app.config[TOKEN_CONFIG]
    return client


def _DistanceToPolyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Each point's distance (px) to the polyline, shape (N,)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(
        np.einsum("pij,ij->pi", points[:, None] - a, ab) / np.maximum((ab**2).sum(1), 1e-12),
        0,
        1,
    )
    nearest = a + t[..., None] * ab
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


def test_drawn_path_is_resampled_along_its_length_and_fitted():
    path, weights = fit_drawn_path(CURVE)
    drawn = np.array(CURVE)
    assert path.shape == (N_PATH_POINTS, 2) and weights.shape == (2, N_KERNELS)
    np.testing.assert_allclose(path[[0, -1]], drawn[[0, -1]])
    assert _DistanceToPolyline(path, drawn).max() < 1e-9
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    # Equal steps along the curve, where the points themselves bunch at its start; a corner
    # shortens the chord of the step across it.
    assert steps.max() - np.median(steps) < 1e-6 and steps.min() > 0.9 * np.median(steps)
    fitted = decode(weights, np.linspace(0, 1, N_PATH_POINTS)).T * [640, 480]
    assert np.abs(fitted - path).max() < 3.0


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([], "path has 0 point(s); draw a path of at least 2 points"),
        ([[10, 10]], "path has 1 point(s)"),
        ([[10, 10], [700, 10]], "path point 1 (700.0, 10.0) px is off the 640x480 image"),
        ([[10, -0.5], [100, 10]], "path point 0 (10.0, -0.5) px is off"),
        ([[10, 10], [float("nan"), 10]], "non-finite"),
        ([[10, 10], [13, 14]], "path is 5.0 px long; draw a path at least 10 px long"),
        ([[10, 10], [10, 10]], "path is 0.0 px long"),
        (
            CIRCLE,
            "the path's start and end are 0.0 px apart: a closed loop gives no goal or direction",
        ),
        (
            NEARLY_CLOSED,
            f"2.0 px apart: a closed loop gives no goal or direction (the end is the "
            f"goal, start -> end the tool's orientation); end the path at least "
            f"{MIN_DRAWN_CHORD_PX:g} px from its start",
        ),
        (_WiggleAtTheEnd(), "the fitted path's start and end are 0.13 px apart (under 1)"),
        ([[1.0, 1.0]] * (MAX_PATH_POINTS + 1), f"at most {MAX_PATH_POINTS} are taken"),
        ([[1, 2, 3], [4, 5, 6]], "path must be a list of [x, y] points"),
    ],
)
def test_bad_drawn_paths_are_refused_with_one_line(points, message):
    with pytest.raises(InputError) as refused:
        fit_drawn_path(points)
    assert message in str(refused.value) and "\n" not in str(refused.value)


def test_chord_limit_is_the_unveil_diagram_s():
    assert MIN_CHORD_PX == unveil.MIN_CHORD_PX


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (b'{"scene": "a", "path": [[1, 2]', "not valid JSON (Expecting ',' delimiter"),
        (b"\xff\xfe", "not UTF-8"),
        (b'[["a"]]', "must be a JSON object; got list"),
        (b'{"path": []}', "lacks key 'scene'"),
        (b'{"scene": "a", "path": [], "extra": 1}', "unknown key 'extra'"),
        (
            b'{"scene": 3, "path": []}',
            "scene must be a scene's name (a string of at most 255 characters); got 3",
        ),
        (b'{"scene": "a", "path": [[1, Infinity]]}', "holds Infinity"),
        (b'{"scene": "a", "path": [[1, NaN]]}', "holds NaN"),
        (b'{"scene": "a", "path": [[1, -1e999]]}', "a number that overflows to -inf (-1e999)"),
        (b'{"scene": "a", "path": [[1, ' + b"9" * 5000 + b"]]}", "holds a 5000-digit integer"),
        (b"[" * 100_000 + b"]" * 100_000, "the request body is nested too deeply"),
        (b'{"scene": "a", "path": [], "scene": "b"}', "repeats key 'scene'"),
        (b'"a"', "must be a JSON object; got str"),
        (b'{"scene": "' + b"a" * 256 + b'", "path": []}', "at most 255 characters); got"),
        (b'{"scene": ["a"], "path": []}', "got ['a']"),
    ],
)
def test_request_bodies_are_checked(body, message):
    with pytest.raises(InputError) as refused:
        parse_request_body(body, ("scene", "path"))
    assert message in str(refused.value) and len(str(refused.value)) < 200


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ({"x": 1}, "path must be a list of [x, y] points; got dict"),
        ([[1, 2], [3]], "path point 1 must be [x, y], two numbers; got [3]"),
        ([[1, 2], [True, 2]], "path point 1"),
        ([[1, 2], ["3", 4]], 'got ["3", 4]'),
        ([[1, 2]] * (MAX_PATH_POINTS + 1), "at most"),
    ],
)
def test_request_paths_are_checked(path, message):
    with pytest.raises(InputError) as refused:
        parse_path(path)
    assert message in str(refused.value)


def _WritePng(path, seed: int, size_wh=(640, 480)):
    """A PNG of random blocks (seeded), so that each file's image is its own."""
    rng = np.random.default_rng(seed)
    blocks = rng.integers(0, 256, (6, 8, 3), dtype=np.uint8)
    image = cv2.resize(blocks, size_wh, interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(path), image)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


@pytest.fixture
def images(tmp_path):
    """A folder of three 640x480 PNGs, a.png, b.png, c.png; returns (folder, their RGB)."""
    folder = tmp_path / "images"
    folder.mkdir()
    rgb = {name: _WritePng(folder / f"{name}.png", i) for i, name in enumerate("abc")}
    return folder, rgb


@pytest.fixture
def serve(tmp_path, images):
    """``serve()``: a Flask test client of an --images annotation of `images` into
    tmp_path/data; the worker threads are stopped at the end."""
    threads = []

    def make():
        run = OneThread()
        threads.append(run)
        annotation = run(ImageAnnotation, images[0], tmp_path / "data", "train")
        return _PageClient(make_annotate_app(annotation, run))

    yield make
    for run in threads:
        run.shutdown()


def _Submit(client, scene, path):
    return client.post("/api/submit", json={"scene": scene, "path": path})


def _Post(client, url, body: bytes):
    """A POST of the raw JSON `body` to `url`."""
    return client.post(url, data=body, content_type="application/json")


def test_images_mode_stores_the_drawn_path_and_moves_on(serve, images, tmp_path):
    client = serve()
    state = client.get("/api/state").get_json()
    assert state["mode"] == "images" and state["scene"]["name"] == "a"
    png = client.get(state["scene"]["image_url"])
    assert png.mimetype == "image/png"
    shown = cv2.cvtColor(cv2.imdecode(np.frombuffer(png.data, np.uint8), 1), cv2.COLOR_BGR2RGB)
    np.testing.assert_array_equal(shown, images[1]["a"])

    reply = _Submit(client, "a", CURVE)
    assert reply.status_code == 200, reply.get_json()
    outcome, state = reply.get_json()["outcome"], reply.get_json()["state"]
    assert outcome["stored_as"] == "train/a" and outcome["success"]
    assert state["scene"]["name"] == "b"
    assert state["progress"] == {"total": 3, "stored": 1, "skipped": 0, "left": 2, "tries": 0}

    sample = load_sample(tmp_path / "data" / "train" / "a")
    np.testing.assert_allclose(sample.path_px, fit_drawn_path(CURVE)[0], atol=1e-9)
    np.testing.assert_array_equal(sample.image, images[1]["a"])
    np.testing.assert_allclose(sample.weights, fit_drawn_path(CURVE)[1], atol=1e-9)
    meta = {"task": "unveil", "policy": "person", "source_image": "a.png", "tries": 1}
    assert sample.meta == meta


def test_server_refuses_bad_requests_with_one_line_and_stores_nothing(serve, tmp_path):
    client = serve()
    bad = [
        (_Post(client, "/api/submit", b"{not json"), 400, "not valid JSON"),
        (_Submit(client, "a", [[5, 5]]), 400, "path has 1 point(s)"),
        (_Submit(client, "a", [[5, 5], [641, 5]]), 400, "is off the 640x480 image"),
        (_Submit(client, "b", CURVE), 400, "'b' is not the current scene, 'a'"),
        (_Submit(client, "zzz", CURVE), 400, "'zzz' is not one of this run's scenes"),
        (_Post(client, "/api/skip", b'{"scene": "a", "path": []}'), 400, "unknown key"),
        (client.get("/api/scenes/1/image.png"), 400, "scene 1 is not the current scene"),
        (client.get("/api/scenes/99/image.png"), 400, "scene 99 is not the current scene"),
        (_Post(client, "/api/submit", b"[" * 2_000_001), 413, "over 2000000 bytes"),
        (client.get("/api/submit"), 405, "405 Method Not Allowed: GET /api/submit"),
        (client.get("/no/such/page"), 404, "nothing at /no/such/page"),
        (client.get("/files/../data/x"), 404, "nothing at"),
    ]
    for reply, status, message in bad:
        error = reply.get_json()["error"]
        assert reply.status_code == status, error
        assert message in error and "\n" not in error and "Traceback" not in error
    assert not any((tmp_path / "data" / "train").iterdir())
    assert client.get("/api/state").get_json()["scene"]["name"] == "a"


def test_a_stored_scene_is_refused(serve):
    client = serve()
    assert _Submit(client, "a", CURVE).status_code == 200
    again = _Submit(client, "a", CURVE)
    assert again.status_code == 400
    assert "'a' is already stored in" in again.get_json()["error"]


def test_a_bug_answers_one_line_and_logs_its_traceback(tmp_path, images, capsys):
    run = OneThread()
    try:
        annotation = run(ImageAnnotation, images[0], tmp_path / "data", "train")

        def broken(name, points):
            raise RuntimeError("disk on fire\nsecond line")

        annotation.submit = broken
        reply = _Submit(_PageClient(make_annotate_app(annotation, run)), "a", CURVE)
    finally:
        run.shutdown()
    assert reply.status_code == 500
    assert reply.get_json()["error"] == (
        "internal error (RuntimeError: disk on fire); the server's log has the traceback"
    )
    assert "Traceback" in capsys.readouterr().err


def test_restart_resumes_after_the_stored_and_skipped_scenes(serve, tmp_path):
    client = serve()
    assert _Submit(client, "a", CURVE).status_code == 200
    skipped = _Post(client, "/api/skip", b'{"scene": "b"}').get_json()
    assert skipped["outcome"]["skipped"] and skipped["state"]["scene"]["name"] == "c"
    (tmp_path / "data" / "train" / ".tmp_half_written").mkdir()

    state = serve().get("/api/state").get_json()
    assert state["scene"]["name"] == "c"
    assert state["progress"] == {"total": 3, "stored": 1, "skipped": 1, "left": 1, "tries": 0}

    client = serve()
    assert _Submit(client, "c", CURVE).status_code == 200
    state = client.get("/api/state").get_json()
    assert state["scene"] is None and state["progress"]["left"] == 0


def test_bad_tries_file_is_refused_at_start(serve, tmp_path):
    client = serve()
    _Post(client, "/api/skip", b'{"scene": "a"}')
    (tmp_path / "data" / "annotate" / "train" / "a" / "tries.json").write_text("{", "utf-8")
    with pytest.raises(InputError, match="tries.json is not readable JSON"):
        serve()
    (tmp_path / "data" / "annotate" / "train" / "a" / "tries.json").write_text(
        '{"tries": [], "skipped": "yes"}', "utf-8"
    )
    with pytest.raises(InputError, match="a list 'tries' and a boolean 'skipped'"):
        serve()


def test_image_folders_are_checked(tmp_path):
    folder = tmp_path / "images"
    with pytest.raises(InputError, match="is not a folder"):
        ImageAnnotation(folder, tmp_path / "data", "train")
    folder.mkdir()
    (folder / "notes.txt").write_text("x", "utf-8")
    with pytest.raises(InputError, match="holds no PNG file"):
        ImageAnnotation(folder, tmp_path / "data", "train")
    _WritePng(folder / "small.png", 0, (320, 240))
    with pytest.raises(InputError, match=r"small.png must be a 640x480 PNG; it is 320x240"):
        ImageAnnotation(folder, tmp_path / "data", "train")
    (folder / "small.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match="it is not a readable PNG"):
        ImageAnnotation(folder, tmp_path / "data", "train")
    (folder / "small.png").unlink()
    _WritePng(folder / "a.png", 0)
    _WritePng(folder / "a.PNG", 1)
    with pytest.raises(InputError, match="several files named 'a'.png"):
        ImageAnnotation(folder, tmp_path / "data", "train")
    (folder / "a.PNG").unlink()
    with pytest.raises(InputError, match="--split must be one of"):
        ImageAnnotation(folder, tmp_path / "data", "validation")
    (tmp_path / "file").write_text("x", "utf-8")
    with pytest.raises(InputError, match="is a file"):
        ImageAnnotation(folder, tmp_path / "file", "train")


def test_busy_port_is_refused(tmp_path, images):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InputError, match=f"--port {port}: cannot listen on 127.0.0.1"):
            make_annotate_server(None, port)
    with pytest.raises(InputError, match="--port must be in"):
        make_annotate_server(None, 70000)


def test_command_refuses_reserved_seeds_and_mixed_options(capsys, tmp_path, images):
    out = str(tmp_path / "data")
    line = refused_line(capsys, ["annotate", "--seeds", "7098:7102", "--out", out])
    assert line.startswith("rgb2dmp annotate: error: --seeds 7098:7102 overlaps TEST_SEEDS")
    line = refused_line(capsys, ["annotate", "--seeds", "5026", "--out", out])
    assert "overlaps EVAL_RANDOM_VIEW_SEEDS [5000, 5027)" in line
    line = refused_line(
        capsys, ["annotate", "--task", "push", "--seeds", "1000:1001", "--out", out]
    )
    assert line.endswith("--task must be one of ['unveil', 'grasp']; got 'push'")
    argv = ["annotate", "--images", str(images[0]), "--viewpoint", "random", "--out", out]
    assert "--viewpoint is for simulated scenes" in refused_line(capsys, argv)
    argv = ["annotate", "--images", str(tmp_path / "none"), "--out", out]
    assert "is not a folder" in refused_line(capsys, argv)
    assert not (tmp_path / "data").exists()


def test_command_prints_the_port_and_the_url_and_stops_on_ctrl_c(
    capsys, monkeypatch, tmp_path, images
):
    def interrupted(server, poll_interval=0.5):
        raise KeyboardInterrupt

    monkeypatch.setattr(BaseWSGIServer, "serve_forever", interrupted)
    argv = ["annotate", "--images", str(images[0]), "--out", str(tmp_path / "data"), "--port", "0"]
    assert cli.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (
        f"annotate: 3 scenes (images) into {tmp_path / 'data' / 'train'}: 0 stored, 0 skipped, "
        "3 left"
    )
    port = int(lines[1].removeprefix("annotate: listening on 127.0.0.1 port "))
    assert lines[2] == f"annotate: open http://127.0.0.1:{port}/ (Ctrl-C stops)"
    assert lines[3:] == ["annotate: stopped", "annotate: 0 stored, 0 skipped, 3 left"]
