"""`rgb2dmp annotate` in a real headless browser (Debian's chromium through its chromedriver and
Selenium): strokes drawn with mouse events, the stored demo.json checked against the drawn
pixels, the page's outcome and refusal texts; for images, unveil scenes and a grasp scene; a
page of another origin that posts to the server and changes nothing. The tests skip where
chromium, chromedriver or selenium is absent; `.ci/run` installs them.

Each test writes screenshots of the page's states into its tmp_path and prints the folder (run
pytest with -s to see it)."""

import contextlib
import http.server
import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request

import cv2
import numpy as np
import pytest

from rgb2dmp.diagrams.annotate.images import ImageAnnotation
from rgb2dmp.diagrams.annotate.server import OneThread, make_annotate_app, make_annotate_server
from rgb2dmp.diagrams.annotate.simulated import SimulatedAnnotation
from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.grasp.annotate import GraspAnnotation
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.policies import straight_grasp
from rgb2dmp.diagrams.grasp.task import GraspSpec, episode_target_kind, grasp_scenario
from rgb2dmp.diagrams.unveil.demonstrator import (
    N_KERNELS,
    FirstSide,
    SweepWeights,
    nominal_sweep,
)
from rgb2dmp.diagrams.unveil.episode import MakeUnveilDiagram
from rgb2dmp.diagrams.unveil.task import UnveilSpec, unveil_scenario
from rgb2dmp.system.pinhole import intrinsics_from_camera_info, project_world_to_pixel
from rgb2dmp.system.samples import load_sample

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")

SLOW_STROKE = [(150, 320), (152, 318), (153, 317), (200, 260), (260, 230), (330, 225)]
"""A stroke in image pixels, its points bunched at the start."""

SEED = 1000
"""A scene of the sim demos' seeds (SIM_DEMO_SEEDS): the demonstrator's nominal sweep to the
tool arm's side unveils its stem (fraction 1.00), the one to the other side leaves it hidden
behind the arm and the leaves (0.00)."""

GRASP_SEED = 120007
"""A grasp scene of GRASP_DEMO_SEEDS whose target, a ball (TARGET_KINDS[seed % 4]), the
`straight` policy grasps and lifts at its first attempt, drawn exactly or moved by a pixel
(9.7-9.8 cm up; the box of seed 120006 came up 5.1-9.2 cm); the next seed's target is a mug."""


@pytest.fixture(scope="module")
def browser():
    """A headless chromium (1400 x 1000 window, device scale 1)."""
    if CHROMIUM is None or CHROMEDRIVER is None:
        pytest.skip(
            "chromium and chromedriver not found (apt-get install chromium chromium-driver)"
        )
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    # lazy: selenium is optional (the test is skipped without it)
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--disable-gpu",
        "--window-size=1400,1000",
        "--force-device-scale-factor=1",
    ):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def _Recording(wsgi_app, seen: list):
    """`wsgi_app` appending (method, path, status) of each request it answers to `seen`."""

    def app(environ, start_response):
        def start(status, headers, *exc_info):
            seen.append((environ["REQUEST_METHOD"], environ["PATH_INFO"], int(status[:3])))
            return start_response(status, headers, *exc_info)

        return wsgi_app(environ, start)

    return app


@contextlib.contextmanager
def _ServingForever(server):
    """`server.serve_forever()` on a thread of this process until the block ends; then the
    server is shut down and closed."""
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield
    finally:
        server.shutdown()
        server.server_close()


@contextlib.contextmanager
def _Serving(annotation_type, *args, seen: list | None = None):
    """The page of an annotation built on its worker thread, served on a free port in a
    thread of this process; yields its URL. With `seen`, each request's (method, path,
    status) is appended to it."""
    run = OneThread()
    annotation = run(annotation_type, *args)
    app = make_annotate_app(annotation, run)
    if seen is not None:
        app.wsgi_app = _Recording(app.wsgi_app, seen)
    server = make_annotate_server(app, 0)
    try:
        with _ServingForever(server):
            yield f"http://127.0.0.1:{server.port}/"
    finally:
        if isinstance(annotation, SimulatedAnnotation):
            run(annotation.close)  # its Meshcat is dropped on the thread that made it
        run.shutdown()


class _Page:
    """The page in the browser: its elements, drawing and screenshots."""

    def __init__(self, driver, url, shots):
        # lazy: selenium is optional (the test is skipped without it)
        from selenium.webdriver.common.by import By

        self.driver, self.shots, self.by = driver, shots, By
        shots.mkdir(parents=True, exist_ok=True)
        driver.get(url)

    def Text(self, element_id: str) -> str:
        return self.driver.find_element(self.by.ID, element_id).text

    def Wait(self, condition, timeout: float = 30.0):
        # lazy: selenium is optional (the test is skipped without it)
        from selenium.webdriver.support.ui import WebDriverWait

        return WebDriverWait(self.driver, timeout, poll_frequency=0.1).until(
            lambda driver: condition()
        )

    def WaitForScene(self, name: str) -> None:
        """Until the canvas shows the image of scene `name`."""
        self.Wait(
            lambda: (
                self.driver.execute_script("return document.getElementById('canvas').dataset.scene")
                == name
            )
        )

    def Draw(self, points_px, *, release: bool = True) -> np.ndarray:
        """One stroke through `points_px` (image pixels) with the mouse; returns where its
        points fall in image pixels (the viewport's integer pixels, mapped back)."""
        # lazy: selenium is optional (the test is skipped without it)
        from selenium.webdriver.common.actions.action_builder import ActionBuilder

        left, top, width, height = self.driver.execute_script(
            "const r = document.getElementById('canvas').getBoundingClientRect();"
            "return [r.left, r.top, r.width, r.height];"
        )
        scale = np.array([640 / width, 480 / height])
        origin = np.array([left, top])
        viewport = np.round(origin + np.asarray(points_px, dtype=float) / scale).astype(int)
        actions = ActionBuilder(self.driver, duration=0)
        mouse = actions.pointer_action
        mouse.move_to_location(*map(int, viewport[0]))
        mouse.pointer_down()
        for x, y in viewport[1:]:
            mouse.move_to_location(int(x), int(y))
        if release:
            mouse.pointer_up()
        actions.perform()
        return (viewport - origin) * scale

    def Click(self, element_id: str) -> None:
        self.driver.find_element(self.by.ID, element_id).click()

    def Shot(self, name: str) -> None:
        self.driver.save_screenshot(str(self.shots / f"{name}.png"))

    def submit(self, outcome: str, timeout: float = 180.0) -> float:
        """Clicks submit and waits until the outcome text holds `outcome` ("try 2"); the
        seconds it took."""
        start = time.perf_counter()
        self.Click("submit")
        self.Wait(lambda: outcome in self.Text("outcome-text"), timeout)
        return time.perf_counter() - start

    def ShotOfOutcome(self, name: str) -> None:
        """A screenshot once the outcome image has loaded."""
        self.Wait(
            lambda: self.driver.execute_script(
                "return document.getElementById('outcome-image').complete"
            )
        )
        self.Shot(name)


def _DistanceToPolyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Each point's distance (px) to the polyline, shape (N,)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(
        np.einsum("pij,ij->pi", points[:, None] - a, ab) / np.maximum((ab**2).sum(1), 1e-12),
        0,
        1,
    )
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=2).min(axis=1)


def _AssertPathIsTheDrawnOne(stored: np.ndarray, drawn: np.ndarray) -> None:
    """The stored path runs along the drawn strokes within 1 px, from the first drawn point to
    the last, and passes within 1 px of every drawn point."""
    assert np.linalg.norm(stored[0] - drawn[0]) <= 1.0, (stored[0], drawn[0])
    assert np.linalg.norm(stored[-1] - drawn[-1]) <= 1.0, (stored[-1], drawn[-1])
    assert _DistanceToPolyline(stored, drawn).max() <= 1.0
    assert _DistanceToPolyline(drawn, stored).max() <= 1.0


@pytest.fixture
def images(tmp_path):
    """Two 640x480 PNGs (seeded random blocks), a.png and b.png."""
    folder = tmp_path / "images"
    folder.mkdir()
    for i, name in enumerate("ab"):
        blocks = np.random.default_rng(i).integers(0, 256, (6, 8, 3), dtype=np.uint8)
        cv2.imwrite(
            str(folder / f"{name}.png"),
            cv2.resize(blocks, (640, 480), interpolation=cv2.INTER_NEAREST),
        )
    return folder


def test_images_page_stores_the_drawn_stroke_and_moves_on(browser, images, tmp_path):
    shots = tmp_path / "screenshots"
    print(f"screenshots: {shots}")
    with _Serving(ImageAnnotation, images, tmp_path / "data", "train") as url:
        page = _Page(browser, url, shots)
        page.WaitForScene("a")
        assert "image a.png: 1 of 2" in page.Text("scene-label")
        page.Shot("images_1_empty")
        first = page.Draw(SLOW_STROKE[:3])
        second = page.Draw(SLOW_STROKE[3:])  # a lifted pen continues the path
        page.Shot("images_2_drawn")
        page.submit("stored as")
        page.WaitForScene("b")
        page.Shot("images_3_stored")
        assert page.Text("outcome-text") == "image a.png: stored as train/a."
        assert "Scenes: 1 stored, 0 skipped, 1 left of 2" in page.Text("progress")
        assert "image b.png: 2 of 2" in page.Text("scene-label")

    sample = load_sample(tmp_path / "data" / "train" / "a")
    _AssertPathIsTheDrawnOne(sample.path_px, np.vstack([first, second]))
    assert sample.meta["policy"] == "person"


def test_images_page_shows_the_server_s_refusal(browser, images, tmp_path):
    shots = tmp_path / "screenshots"
    print(f"screenshots: {shots}")
    with _Serving(ImageAnnotation, images, tmp_path / "data", "train") as url:
        page = _Page(browser, url, shots)
        page.WaitForScene("a")
        page.Click("submit")
        page.Wait(lambda: page.Text("message"))
        assert page.Text("message") == "path has 0 point(s); draw a path of at least 2 points"
        page.Draw([(300, 200)])  # a click: one point
        page.Click("submit")
        page.Wait(lambda: "1 point" in page.Text("message"))
        assert page.Text("message") == "path has 1 point(s); draw a path of at least 2 points"
        assert browser.find_element(page.by.ID, "message").get_attribute("class") == "error"
        page.Shot("images_4_refused")
        page.Click("undo")
        page.Draw([(600, 50), (640 + 40, 60), (640 + 80, 70), (630, 80)])  # leaves the image
        page.submit("stored as")
    sample = load_sample(tmp_path / "data" / "train" / "a")
    assert sample.path_px[:, 0].max() <= 640  # the points off the image were not taken


ATTACK_PAGE = r"""<!doctype html>
<html><body>
<iframe name="text-sink"></iframe><iframe name="form-sink"></iframe>
<form id="text" method="POST" action="ANNOTATE/api/submit" enctype="text/plain"
      target="text-sink"><input name='SUBMIT_NAME' value='SUBMIT_VALUE'></form>
<form id="form" method="POST" action="ANNOTATE/api/skip" target="form-sink">
  <input name="scene" value="a"></form>
<script>
(async () => {
  const submit = JSON.stringify({scene: "a", path: PATH});
  const tries = [
    ["/api/submit", {method: "POST", mode: "no-cors", body: submit}],
    ["/api/submit", {method: "POST", mode: "no-cors", body: new URLSearchParams({scene: "a"})}],
    ["/api/skip", {method: "POST", mode: "no-cors", body: JSON.stringify({scene: "a"})}],
    ["/api/submit", {method: "POST", mode: "cors", body: submit,
                     headers: {"Content-Type": "application/json"}}],
  ];
  const outcomes = [];
  for (const [path, init] of tries) {
    try {
      await fetch("ANNOTATE" + path, init);
      outcomes.push("answered");
    } catch (error) {
      outcomes.push("blocked");
    }
  }
  document.getElementById("text").submit();
  document.getElementById("form").submit();
  const sandboxed = document.createElement("iframe");  // its requests' Origin is "null"
  sandboxed.sandbox = "allow-forms allow-scripts";
  sandboxed.srcdoc = '<form method="POST" action="ANNOTATE/api/skip">' +
    '<input name="scene" value="a"></form><script>document.forms[0].submit()<\/script>';
  document.body.appendChild(sandboxed);
  document.title = outcomes.join(" ");
})();
</script>
</body></html>
"""
"""A page of another origin that tries to store a path for scene "a" and to skip it: "simple"
fetches (no preflight; text/plain and form bodies), a fetch that needs a preflight, a
text/plain form whose body reads as JSON, a form-encoded form, and a form of a sandboxed frame
(Origin "null"); its title lists the fetches' outcomes. ANNOTATE stands for the server's URL,
PATH for the path, SUBMIT_NAME and SUBMIT_VALUE for the text/plain form's field."""


@contextlib.contextmanager
def _AttackPage(annotate_url: str, path_px):
    """ATTACK_PAGE aimed at `annotate_url` (no trailing slash), served on a free port of
    127.0.0.1 (another origin: another port) by a thread of this process; yields its URL."""
    # A text/plain form's body is name=value: {"scene": "a", "path": [...], "pad": "="}.
    submit = json.dumps({"scene": "a", "path": path_px, "pad": ""})
    name, value = submit[:-2], submit[-2:]
    page = (
        ATTACK_PAGE.replace("ANNOTATE", annotate_url)
        .replace("SUBMIT_NAME", name)
        .replace("SUBMIT_VALUE", value)
        .replace("PATH", json.dumps(path_px))
        .encode()
    )

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    with _ServingForever(server):
        yield f"http://127.0.0.1:{server.server_address[1]}/"


def test_a_page_of_another_origin_cannot_store_or_skip(browser, images, tmp_path):
    seen = []
    drawn = [list(map(float, p)) for p in SLOW_STROKE]
    with _Serving(ImageAnnotation, images, tmp_path / "data", "train", seen=seen) as url:
        annotate = url.rstrip("/")
        with _AttackPage(annotate, drawn) as attack_url:
            page = _Page(browser, attack_url, tmp_path / "screenshots")
            page.Wait(lambda: browser.title)
            # The simple fetches reach the server (their answers unreadable); the preflight is
            # refused, so its POST is never sent.
            assert browser.title == "answered answered answered blocked"
            page.Wait(lambda: sum(method == "POST" for method, _, _ in seen) == 6, timeout=20)
        time.sleep(0.5)  # nothing more arrives
        posts = sorted(s for s in seen if s[0] == "POST")
        assert posts == [("POST", "/api/skip", 403)] * 3 + [("POST", "/api/submit", 403)] * 3, seen
        assert [s for s in seen if s[0] == "OPTIONS"] == [("OPTIONS", "/api/submit", 403)]
        with urllib.request.urlopen(url + "api/state") as reply:
            state = json.load(reply)
    assert state["scene"]["name"] == "a" and state["scene"]["tries"] == 0
    assert state["progress"] == {"total": 2, "stored": 0, "skipped": 0, "left": 2, "tries": 0}
    assert not any((tmp_path / "data" / "train").iterdir())
    assert not (tmp_path / "data" / "annotate" / "train" / "a").exists()


class _Annotate:
    """``rgb2dmp annotate --seeds SEED:SEED+2`` in its own process (the console command), its
    stdout collected by a thread; stderr goes to `log`."""

    def __init__(self, out, log):
        argv = [
            sys.executable,
            "-m",
            "rgb2dmp.diagrams.commands.cli",
            "annotate",
            "--task",
            "unveil",
        ]
        argv += ["--seeds", f"{SEED}:{SEED + 2}", "--out", str(out), "--port", "0"]
        # Faulthandler: a SIGABRT writes every thread's stack to `log` (a stop that hangs).
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"}
        # Ctrl-C as at a terminal: a test run started in the background (a shell's `&`) passes
        # SIGINT on ignored, and Python keeps an ignored SIGINT ignored.
        self.process = subprocess.Popen(
            argv,
            stdout=subprocess.PIPE,
            stderr=log,
            text=True,
            env=env,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
        self.lines = queue.Queue()
        self.stdout = []
        self.reader = threading.Thread(target=self._Read, daemon=True)
        self.reader.start()

    def _Read(self):
        for line in self.process.stdout:
            self.stdout.append(line)
            self.lines.put(line)

    def Url(self, deadline_s: float = 120.0) -> str:
        """The page's URL, once the command prints it."""
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=1.0)
            except queue.Empty:
                if self.process.poll() is not None:
                    break
                continue
            if "open http://" in line:
                return line.split("open ")[1].split()[0]
        raise AssertionError(f"no URL printed by the server; stdout: {self.stdout}")

    def Stop(self) -> str:
        """Ctrl-C; returns the whole stdout once the command has ended (exit status 0)."""
        self.process.send_signal(signal.SIGINT)
        try:
            status = self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.send_signal(signal.SIGABRT)  # the threads' stacks into the log
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
            raise AssertionError(
                f"the command did not stop within 60 s of Ctrl-C (thread stacks in its stderr "
                f"log); stdout: {self.stdout}"
            ) from None
        self.reader.join(timeout=10)
        assert status == 0, self.stdout
        return "".join(self.stdout)


def _NominalSweeps() -> dict[str, np.ndarray]:
    """The demonstrator's nominal sweeps of scene SEED (pixels, shape (100, 2)): to the tool
    arm's side ("unveils") and to the other ("fails")."""
    unveil = MakeUnveilDiagram(
        unveil_scenario(UnveilSpec(SEED)), FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
    )
    side = FirstSide(unveil, "tool")
    return {
        name: SweepWeights(unveil, nominal_sweep(s))[1]
        for name, s in (("unveils", side), ("fails", -side))
    }


@pytest.mark.slow
def test_unveil_page_executes_tries_and_keeps_the_success(browser, tmp_path):
    shots = tmp_path / "screenshots"
    print(f"screenshots: {shots}")
    sweeps = _NominalSweeps()
    out = tmp_path / "data"
    with open(tmp_path / "server.log", "w") as log:
        command = _Annotate(out, log)
        try:
            url = command.Url()
            assert url.startswith("http://127.0.0.1:")
            page = _Page(browser, url, shots)
            page.WaitForScene("person_001000")
            assert "scene seed 1000: 1 of 2 (0 tries so far)" in page.Text("scene-label")
            page.Shot("unveil_1_empty")

            # Every fourth point of the sweep, as mouse moves.
            drawn_fail = page.Draw(sweeps["fails"][::4])
            page.Shot("unveil_2_drawn")
            seconds_fail = page.submit("try 1")
            text = page.Text("outcome-text")
            assert text.startswith("scene seed 1000, try 1: not unveiled, visible stem fraction")
            assert text.endswith("(success at ≥ 0.8); draw again.")
            page.Wait(
                lambda: (
                    browser.execute_script(
                        "return document.getElementById('outcome-image').naturalWidth"
                    )
                    == 640
                )
            )
            page.Shot("unveil_3_outcome_failure")
            link = browser.find_element(page.by.ID, "recording-link").get_attribute("href")
            with urllib.request.urlopen(link) as reply:
                assert reply.headers.get_content_type() == "text/html"
                assert b"meshcat" in reply.read().lower()
            assert "(1 try so far)" in page.Text("scene-label")

            drawn = page.Draw(sweeps["unveils"][::4])
            seconds = page.submit("try 2")
            text = page.Text("outcome-text")
            assert text.startswith("scene seed 1000, try 2: unveiled, visible stem fraction")
            assert text.endswith("stored as train/person_001000. On to the next scene.")
            page.WaitForScene("person_001001")
            page.ShotOfOutcome("unveil_4_outcome_success")
            progress = page.Text("progress")
            assert "1 stored (unveiled), 0 skipped, 1 left of 2; 2 tries in all" in progress
            print(f"submit -> outcome: {seconds_fail:.1f} s (failure), {seconds:.1f} s (success)")
        finally:
            stdout = command.Stop()
        assert "scene seed 1000: try 2, unveiled, visible stem fraction" in stdout
        assert stdout.endswith("annotate: 1 stored, 0 skipped, 1 left\n")

    sample = load_sample(out / "train" / "person_001000")
    _AssertPathIsTheDrawnOne(sample.path_px, drawn)
    meta = sample.meta
    assert meta["policy"] == "person" and meta["scene_seed"] == SEED and meta["tries"] == 2
    fractions = meta["visible_stem_fraction_per_try"]
    assert fractions[0] < 0.8 <= fractions[1] == round(meta["visible_stem_fraction"], 4)
    tries = json.loads((out / "annotate" / "train" / "person_001000" / "tries.json").read_text())
    assert [t["success"] for t in tries["tries"]] == [False, True]
    _AssertPathIsTheDrawnOne(np.array(tries["tries"][0]["path_px"]), drawn_fail)

    # A restart resumes at the next scene.
    with open(tmp_path / "server_again.log", "w") as log:
        command = _Annotate(out, log)
        try:
            with urllib.request.urlopen(command.Url() + "api/state") as reply:
                state = json.load(reply)
        finally:
            command.Stop()
    assert state["scene"]["name"] == "person_001001"
    assert state["progress"] == {"total": 2, "stored": 1, "skipped": 0, "left": 1, "tries": 2}


def _StraightApproach(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The `straight` policy's path of grasp scene `seed` in pixels, shape (50, 2) (a straight
    line at constant yaw), and the target's centre in pixels."""
    scenario = grasp_scenario(GraspSpec(seed, episode_target_kind(seed, None)))
    info = MakeGraspDiagram(scenario, FixedWeightsPolicy(np.zeros((3, 10)))).station.info
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    path_W, _ = straight_grasp(info.scene, base_xy)
    intrinsics = intrinsics_from_camera_info(info.camera_info)
    centre_W = info.scene.target.pose.translation()[None, :]
    return (
        project_world_to_pixel(path_W, *intrinsics, info.X_WC),
        project_world_to_pixel(centre_W, *intrinsics, info.X_WC)[0],
    )


@pytest.mark.slow
def test_grasp_page_names_the_target_and_keeps_the_drawn_approach_that_lifts_it(browser, tmp_path):
    shots = tmp_path / "screenshots"
    print(f"screenshots: {shots}")
    approach, target_px = _StraightApproach(GRASP_SEED)
    out = tmp_path / "data"
    name, label = f"person_{GRASP_SEED:06d}", f"scene seed {GRASP_SEED}"
    with _Serving(GraspAnnotation, range(GRASP_SEED, GRASP_SEED + 2), out, "train") as url:
        page = _Page(browser, url, shots)
        page.WaitForScene(name)
        with urllib.request.urlopen(url + "api/scenes/0/image.png") as reply:
            shown = cv2.imdecode(np.frombuffer(reply.read(), np.uint8), cv2.IMREAD_COLOR)
        assert f"{label}: 1 of 2 (0 tries so far)" in page.Text("scene-label")
        assert page.Text("target") == "Target: the ball"
        assert page.Text("help").startswith("Grasp the ball: draw the path of the gripper's")
        page.Shot("grasp_1_empty")

        drawn = page.Draw(approach[::7])  # every seventh point, the last one included
        page.Shot("grasp_2_drawn")
        seconds = page.submit("try 1")
        text = page.Text("outcome-text")
        assert text.startswith(
            f"{label}, try 1: grasped and lifted at attempt 1, the ball's lowest point "
        )
        assert text.endswith(f"stored as train/{name}. On to the next scene.")
        page.WaitForScene(f"person_{GRASP_SEED + 1:06d}")
        assert page.Text("target") == "Target: the mug"
        page.ShotOfOutcome("grasp_3_outcome_success")
        progress = page.Text("progress")
        assert "1 stored (grasped), 0 skipped, 1 left of 2; 1 try in all" in progress
        print(f"submit -> outcome: {seconds:.1f} s (grasp, success)")

    sample = load_sample(out / "train" / name)
    np.testing.assert_array_equal(sample.image, cv2.cvtColor(shown, cv2.COLOR_BGR2RGB))
    _AssertPathIsTheDrawnOne(sample.path_px[:, :2], drawn)
    dx, dy = drawn[-1] - drawn[0]
    np.testing.assert_allclose(sample.path_px[:, 2], np.arctan2(dy, dx), atol=1e-6)
    meta = sample.meta
    assert (meta["task"], meta["policy"], meta["scene_seed"], meta["target_kind"]) == (
        "grasp",
        "person",
        GRASP_SEED,
        "ball",
    )
    assert meta["tries"] == 1 and meta["failure_per_try"] == [None]
    assert meta["outcome"]["success_attempt"] == 1 and meta["outcome"]["target_height"] >= 0.05
    mask = sample.target_mask
    assert 500 < mask.sum() < 0.05 * mask.size
    assert mask[int(target_px[1]), int(target_px[0])]  # the ball's centre is in its mask
