"""`rgb2dmp annotate --task grasp` without simulating: the drawn approach's constant yaw, the
grasp page's state and outcome wording, the tries and the stored grasp sample (the episode
replaced by a stand-in), the grasp sample's meta shared with the grasp demos, and the refusals
of grasp seeds and options. The page executing a real grasp is
tests/test_annotate_browser.py."""

import json
from dataclasses import replace
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from helpers import refused_line

from rgb2dmp.diagrams.annotate.path_fit import (
    MIN_DRAWN_CHORD_PX,
    N_KERNELS,
    N_PATH_POINTS,
    fit_drawn_path,
    fit_grasp_path,
)
from rgb2dmp.diagrams.annotate.server import TOKEN_CONFIG, OneThread, make_annotate_app
from rgb2dmp.diagrams.annotate.simulated import BuiltScene
from rgb2dmp.diagrams.grasp import annotate as grasp_annotate
from rgb2dmp.diagrams.grasp.annotate import GraspAnnotation, grasp_outcome_text
from rgb2dmp.diagrams.grasp.demos import grasp_demo_options, grasp_sample
from rgb2dmp.diagrams.grasp.results import GraspAttempt, GraspResult
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import load_sample

BENT = [[300.0, 400.0], [300.0, 380.0], [305.0, 340.0], [330.0, 290.0], [380.0, 250.0]]
"""A drawn approach that bends: its tangent turns, its start -> end direction is one."""

SEEDS = range(120006, 120008)
"""Two scenes of GRASP_DEMO_SEEDS: a box (TARGET_KINDS[120006 % 4]) and a ball."""


def test_grasp_yaw_is_the_direction_from_the_drawn_start_to_the_drawn_end():
    path, weights = fit_grasp_path(BENT)
    xy, weights_xy = fit_drawn_path(BENT)
    assert path.shape == (N_PATH_POINTS, 3) and weights.shape == (3, N_KERNELS)
    np.testing.assert_array_equal(path[:, :2], xy)
    chord = np.arctan2(250.0 - 400.0, 380.0 - 300.0)
    np.testing.assert_allclose(path[:, 2], chord)
    assert abs(-np.pi / 2 - chord) > 0.4  # not the first step's direction, straight up
    np.testing.assert_allclose(weights[:2], weights_xy, atol=1e-12)
    # The DMP's yaw row is that constant: x / width, y / height, yaw / 2 pi.
    decoded = decode(weights, np.linspace(0, 1, 50)).T * [640, 480, 2 * np.pi]
    np.testing.assert_allclose(decoded[:, 2], chord, atol=1e-6)


@pytest.mark.parametrize(
    ("end", "yaw"),
    [((400, 200), 0.0), ((300, 300), np.pi / 2), ((300, 100), -np.pi / 2), ((200, 200), np.pi)],
)
def test_grasp_yaw_runs_from_image_x_towards_image_y(end, yaw):
    path, _ = fit_grasp_path([[300, 200], list(end)])
    assert abs(np.angle(np.exp(1j * (path[0, 2] - yaw)))) < 1e-12


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (
            [[100, 100], [200, 100], [200, 200], [104, 103]],
            f"the path's start and end are 5.0 px apart: a closed loop gives no goal or "
            f"direction (the end is the goal, start -> end the tool's orientation); end the path "
            f"at least {MIN_DRAWN_CHORD_PX:g} px from its start",
        ),
        ([[10, 10]], "path has 1 point(s); draw a path of at least 2 points"),
        ([[10, 10], [10, 700]], "path point 1 (10.0, 700.0) px is off the 640x480 image"),
    ],
)
def test_bad_grasp_paths_are_refused_with_one_line(points, message):
    with pytest.raises(InputError) as refused:
        fit_grasp_path(points)
    assert str(refused.value).startswith(message) and "\n" not in str(refused.value)


def _Result(success: bool, kind_height: float, path_px=None, mask=None) -> GraspResult:
    """A GraspResult of one attempt (an empty grasp, or a success)."""
    path_px = np.zeros((N_PATH_POINTS, 3)) if path_px is None else path_px
    image = np.zeros((480, 640, 3), np.uint8)
    attempt = GraspAttempt(
        t0=0.0,
        weights=np.zeros((3, N_KERNELS)),
        path_px=path_px,
        path_W=np.zeros((len(path_px), 3)),
        width_closed=0.061234 if success else 0.0012,
        held=success,
        success=success,
        slip=0.0012345 if success else None,
        image=image,
        target_mask=mask,
    )
    return GraspResult(
        success=success,
        success_attempt=1 if success else None,
        failure=None if success else "empty grasp",
        attempts=[attempt],
        target_height=kind_height,
        image_after=image,
    )


def test_grasp_outcome_in_words_names_the_attempt_or_the_failure_and_the_height():
    assert grasp_outcome_text(_Result(True, 0.0922), "box", 0.05) == (
        "grasped and lifted at attempt 1, the box's lowest point 9.2 cm above the table "
        "(success: held by both fingers, 5 cm up)"
    )
    assert grasp_outcome_text(_Result(False, -0.0004), "mug", 0.05).startswith(
        "not grasped (empty grasp), the mug's lowest point -0.0 cm above the table"
    )


def test_grasp_sample_holds_the_attempt_s_path_with_its_yaw_unwrapped_and_the_outcome():
    path_px = np.column_stack([np.linspace(100, 200, 4), np.full(4, 50.0), [3.0, 3.1, -3.1, -3.0]])
    mask = np.zeros((480, 640), bool)
    result = _Result(True, 0.09876, path_px, mask)
    image, path, meta, target_mask = grasp_sample(result, 120006, "box", "person")
    assert image is result.attempts[0].image and target_mask is mask
    np.testing.assert_allclose(path[:, 2], [3.0, 3.1, 2 * np.pi - 3.1, 2 * np.pi - 3.0])
    np.testing.assert_array_equal(path[:, :2], path_px[:, :2])
    assert json.dumps(meta) == json.dumps(
        {
            "task": "grasp",
            "scene_seed": 120006,
            "target_kind": "box",
            "policy": "person",
            "outcome": {
                "success_attempt": 1,
                "width_closed": 0.06123,
                "slip": 0.00123,
                "target_height": 0.0988,
            },
        }
    )


def test_grasp_sample_of_a_second_attempt_holds_that_attempt_s_image_path_and_mask():
    first = _Result(False, 0.0).attempts[0]
    path_px = np.column_stack([np.linspace(100, 200, 4), np.full(4, 50.0), np.zeros(4)])
    mask = np.ones((480, 640), bool)
    second = _Result(True, 0.09, path_px, mask)
    result = replace(second, success_attempt=2, attempts=[first, second.attempts[0]])
    image, path, meta, target_mask = grasp_sample(result, 120007, "ball", "demonstrator")
    assert image is second.attempts[0].image and target_mask is mask
    np.testing.assert_array_equal(path[:, :2], path_px[:, :2])
    assert meta["outcome"]["success_attempt"] == 2
    assert meta["outcome"]["width_closed"] == 0.06123


TARGET_PX = (320, 200)
"""Where the stand-in scene's target lies (pixels)."""


class _StandInGrasp(GraspAnnotation):
    """GraspAnnotation on a stand-in scene: a grey image with a disk for the target at
    TARGET_PX, no station (`_StandInRunGrasp` runs its tries)."""

    def _BuildScene(self, scene, meshcat):
        image = np.full((480, 640, 3), 90, np.uint8)
        cv2.circle(image, TARGET_PX, 30, (200, 40, 40), -1)
        policy = self._PersonPolicy(3)
        episode = SimpleNamespace(options=grasp_demo_options(), policy=policy, image=image)
        return BuiltScene(scene.name, episode, policy, image)


def _StandInRunGrasp(calls: list):
    """A RunGrasp of the stand-in scene: the first try is an empty grasp, later ones lift the
    target 9.22 cm; the attempt's path is the DMP of the weights the try set."""

    def RunGrasp(grasp, *, configure, record_html):
        context = grasp.policy.CreateDefaultContext()
        configure(context)
        weights = grasp.policy.get_output_port().Eval(context).reshape(3, N_KERNELS)
        path_px = decode(weights, np.linspace(0, 1, N_PATH_POINTS)).T * [640, 480, 2 * np.pi]
        calls.append(weights)
        success = len(calls) > 1
        mask = np.all(grasp.image == (200, 40, 40), axis=2)
        result = _Result(success, 0.0922 if success else 0.0, path_px, mask)
        result.attempts[0].image = grasp.image
        record_html.write_text("<html>meshcat</html>", encoding="utf-8")
        return result

    return RunGrasp


def test_grasp_tries_are_kept_until_a_success_stores_the_grasp_sample(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(grasp_annotate, "RunGrasp", _StandInRunGrasp(calls))
    drawn = [[300.0, 420.0], [310.0, 330.0], [322.0, 240.0]]
    run = OneThread()
    annotation = run(_StandInGrasp, SEEDS, tmp_path / "data", "train")
    try:
        app = make_annotate_app(annotation, run)
        client = app.test_client()
        client.environ_base["HTTP_X_ANNOTATE_TOKEN"] = app.config[TOKEN_CONFIG]
        state = client.get("/api/state").get_json()
        assert (state["mode"], state["kept"], state["task"]) == ("grasp", "grasped", "grasp")
        scene = state["scene"]
        assert (scene["name"], scene["label"], scene["target"]) == (
            "person_120006",
            "scene seed 120006",
            "box",
        )
        assert scene["help"].startswith("Grasp the box: draw the path of the gripper's finger tips")

        first = client.post("/api/submit", json={"scene": "person_120006", "path": drawn})
        outcome = first.get_json()["outcome"]
        assert first.status_code == 200, outcome
        assert outcome["result"].startswith("not grasped (empty grasp), the box's lowest point")
        assert (outcome["success"], outcome["stored_as"], outcome["failure"]) == (
            False,
            None,
            "empty grasp",
        )
        assert first.get_json()["state"]["scene"]["tries"] == 1
        np.testing.assert_allclose(calls[0], fit_grasp_path(drawn)[1])  # the weights executed

        second = client.post("/api/submit", json={"scene": "person_120006", "path": drawn})
        outcome, state = second.get_json()["outcome"], second.get_json()["state"]
        assert outcome["success"] and outcome["stored_as"] == "train/person_120006"
        assert outcome["success_attempt"] == 1 and outcome["target_height"] == 0.0922
        assert outcome["result"].startswith("grasped and lifted at attempt 1")
        assert state["scene"]["target"] == "ball" and state["progress"]["tries"] == 2
        assert state["progress"]["stored"] == 1
    finally:
        run(annotation.close)  # the Meshcat is dropped on the thread that made it
        run.shutdown()

    sample = load_sample(tmp_path / "data" / "train" / "person_120006")
    meta = sample.meta
    assert (meta["task"], meta["policy"], meta["scene_seed"], meta["target_kind"]) == (
        "grasp",
        "person",
        120006,
        "box",
    )
    assert meta["tries"] == 2 and meta["failure_per_try"] == ["empty grasp", None]
    assert meta["outcome"]["success_attempt"] == 1
    np.testing.assert_allclose(sample.path_px[:, :2], fit_grasp_path(drawn)[0][:, :2], atol=0.5)
    np.testing.assert_allclose(sample.path_px[:, 2], np.arctan2(240 - 420, 322 - 300), atol=1e-6)
    mask = sample.target_mask
    assert mask[TARGET_PX[1], TARGET_PX[0]] and mask.sum() == pytest.approx(np.pi * 30**2, rel=0.05)
    tries = json.loads(
        (tmp_path / "data" / "annotate" / "train" / "person_120006" / "tries.json").read_text()
    )
    assert [t["failure"] for t in tries["tries"]] == ["empty grasp", None]
    assert np.array(tries["tries"][0]["path_px"]).shape == (N_PATH_POINTS, 3)


def test_grasp_closed_loop_is_refused_before_a_try(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(grasp_annotate, "RunGrasp", _StandInRunGrasp(calls))
    loop = [[300.0, 420.0], [360.0, 330.0], [240.0, 330.0], [302.0, 416.0]]
    run = OneThread()
    annotation = run(_StandInGrasp, SEEDS, tmp_path / "data", "train")
    try:
        app = make_annotate_app(annotation, run)
        reply = app.test_client().post(
            "/api/submit",
            json={"scene": "person_120006", "path": loop},
            headers={"X-Annotate-Token": app.config[TOKEN_CONFIG]},
        )
        state = app.test_client().get("/api/state").get_json()
    finally:
        run(annotation.close)
        run.shutdown()
    assert reply.status_code == 400 and reply.get_json()["error"].startswith(
        "the path's start and end are 4.5 px apart: a closed loop gives no goal or direction"
    )
    assert not calls and state["scene"]["tries"] == 0


@pytest.mark.parametrize(
    ("seeds", "overlap"),
    [
        ("130000:130001", "130000:130001 overlaps GRASP_VALIDATION_SEEDS [130000, 130200) ("),
        ("130250", "130250:130251 overlaps GRASP_TEST_SEEDS [130200, 130300)"),
        ("130379:130400", "130379:130400 overlaps GRASP_EVAL_SEEDS [130300, 130380) (the grasp"),
        ("130470", "130470:130471 overlaps GRASP_CONFIRM_SEEDS [130400, 130480) (the grasp"),
        ("103100:103101", "103100:103101 overlaps SEGMENTATION_SEEDS['dev'] [103000, 103200)"),
    ],
)
def test_command_refuses_the_grasp_evaluation_and_segmentation_seeds(
    capsys, tmp_path, seeds, overlap
):
    argv = ["annotate", "--task", "grasp", "--seeds", seeds, "--out", str(tmp_path / "data")]
    line = refused_line(capsys, argv)
    assert line.startswith(f"rgb2dmp annotate: error: --seeds {overlap}")
    assert line.endswith("e.g. 120000:120100 (GRASP_DEMO_SEEDS)")
    assert not (tmp_path / "data").exists()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--target", "cup"], "--target must be one of ['mug', 'can', 'box', 'ball']; got 'cup'"),
        (["--viewpoint", "random"], "--viewpoint is for --task unveil, not --task grasp"),
        (["--background", "mixed"], "--background is for --task unveil, not --task grasp"),
    ],
)
def test_command_refuses_bad_grasp_options(capsys, tmp_path, options, message):
    argv = ["annotate", "--task", "grasp", "--seeds", "120000:120002", *options]
    line = refused_line(capsys, [*argv, "--out", str(tmp_path / "data")])
    assert line.endswith(message)
    assert not (tmp_path / "data").exists()


def test_command_keeps_images_and_target_to_their_tasks(capsys, tmp_path):
    out = str(tmp_path / "data")
    argv = ["annotate", "--task", "grasp", "--images", str(tmp_path), "--out", out]
    assert "--images stores unveil paths only: a grasp sample needs its target's mask" in (
        refused_line(capsys, argv)
    )
    argv = ["annotate", "--seeds", "1000:1001", "--target", "mug", "--out", out]
    assert refused_line(capsys, argv).endswith("--target is for --task grasp, not --task unveil")
    assert not (tmp_path / "data").exists()


def test_target_option_sets_every_scene_s_kind(tmp_path):
    annotation = GraspAnnotation(SEEDS, tmp_path / "data", "dev", "mug")
    assert [s.target for s in annotation.scenes] == ["mug", "mug"]
    state = annotation.state()
    assert state["split"] == "dev" and state["scene"]["help"].startswith("Grasp the mug")
    by_seed = GraspAnnotation(SEEDS, tmp_path / "data", "dev")
    assert [s.target for s in by_seed.scenes] == ["box", "ball"]
    with pytest.raises(InputError, match="--split must be one of"):
        GraspAnnotation(SEEDS, tmp_path / "data", "validation")
