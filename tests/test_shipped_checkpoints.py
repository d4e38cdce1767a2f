"""Every shipped checkpoint loads, fits the size budget and runs: on a real demo image its path
lies inside the image; the side checkpoint names the weights of the path network it completes."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from conftest import CHECKPOINTS

from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.grasp.checkpoint import SEGMENTER_FOLDER, load_grasp_checkpoint
from rgb2dmp.diagrams.grasp.task import GraspSpec, grasp_scenario
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.learned.checkpoint import MODEL_FILE, config_view_features, load_checkpoint
from rgb2dmp.learned.network_base import NetworkBase
from rgb2dmp.learned.perception import DmpPerception
from rgb2dmp.learned.side_checkpoint import is_side_checkpoint, load_side_checkpoint
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample
from rgb2dmp.system.viewpoint import view_features

FOLDERS = sorted(p.name for p in CHECKPOINTS.iterdir() if (p / MODEL_FILE).is_file())
SIDE = [name for name in FOLDERS if is_side_checkpoint(CHECKPOINTS / name)]
GRASP = [name for name in FOLDERS if (CHECKPOINTS / name / SEGMENTER_FOLDER).is_dir()]
SHIPPED = [name for name in FOLDERS if name not in SIDE + GRASP]
MAX_BYTES = 50 * 1024 * 1024
"""The size budget of one shipped checkpoint's weights."""


def _slow_resnets(names):
    """The Resnet-DMPs' first forward pass takes 3-5 s on 2 cores: those cases are slow."""
    return [
        pytest.param(n, marks=pytest.mark.slow) if "resnet" in n else pytest.param(n) for n in names
    ]


# The default camera (DEVELOPERS.md, "World conventions"): 0.68 m in front of the vine plane
# x = 0.03, optical axis along world +x, image x along world -y, image y along world -z.
X_WC = np.array([[0, 0, 1, -0.68], [-1, 0, 0, 0], [0, -1, 0, 1.0], [0, 0, 0, 1]], dtype=float)
INTRINSICS = (615.0, 615.0, 320.0, 240.0)
VIEW = view_features(X_WC, INTRINSICS, (640, 480), (0.03, 0.0, 1.0), (-1.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def real_image(real_data) -> np.ndarray:
    """The first real dev sample's image (RGB, 480 x 640)."""
    return load_sample(list_samples(real_data, "dev")[0]).image


def _path_inside_the_image(weights: np.ndarray) -> None:
    path = decode(weights, np.linspace(0.0, 1.0, 50))  # x / width, y / height
    assert path.shape == (2, 50)
    assert path.min() >= 0.0 and path.max() <= 1.0, (path.min(axis=1), path.max(axis=1))


def test_the_shipped_set_is_the_documented_one():
    assert SIDE == ["unveil_sim_side_net"]
    assert GRASP == ["grasp_dense_resnet18", "grasp_paper_resnet18", "grasp_sim_resnet18"]
    assert SHIPPED == [
        "unveil_mockup_resnet18",
        "unveil_real_finetuned",
        "unveil_real_resnet18",
        "unveil_real_resnet18_simpretrained",
        "unveil_real_vimednet",
        "unveil_sim_image_only",
        "unveil_sim_resnet18",
        "unveil_sim_vimednet",
    ]


@pytest.mark.parametrize("name", _slow_resnets(SHIPPED))
def test_loads_fits_and_predicts_a_path_inside_the_image(name, real_image):
    folder = CHECKPOINTS / name
    assert (folder / MODEL_FILE).stat().st_size <= MAX_BYTES
    model, config = load_checkpoint(folder)
    assert isinstance(model, NetworkBase) and not model.training
    for extra in ("losses.csv", "losses.png"):
        assert (folder / extra).stat().st_size > 0, extra
    view = VIEW if config_view_features(config) else None
    weights = DmpPerception(model, config).Predict(real_image, view=view)
    assert weights.shape == (config["n_dofs"], config["n_kernels"])
    _path_inside_the_image(weights)


@pytest.mark.parametrize("name", _slow_resnets(["unveil_sim_resnet18", "unveil_sim_vimednet"]))
def test_the_sim_networks_are_two_sided_and_given_the_viewpoint(name, real_image):
    """Both sim networks predict a path for each side and a side; the side they choose is the
    path they return."""
    perception = DmpPerception.FromCheckpoint(CHECKPOINTS / name)
    model = perception.network
    assert model.view_head is not None and config_view_features(perception.config) == 3
    with pytest.raises(ValueError, match="view"):
        perception.Predict(real_image)
    weights = perception.Predict(real_image, view=VIEW)
    _path_inside_the_image(weights)


def test_the_side_checkpoint_names_the_weights_of_the_shipped_sim_resnet_dmp():
    (name,) = SIDE
    folder = CHECKPOINTS / name
    assert (folder / MODEL_FILE).stat().st_size <= MAX_BYTES
    net, config, model, _ = load_side_checkpoint(folder)
    paths = (folder / config["paths_checkpoint"]).resolve()
    assert paths == CHECKPOINTS / "unveil_sim_resnet18"
    recorded = config["paths_model_sha256"]
    assert hashlib.sha256((paths / MODEL_FILE).read_bytes()).hexdigest() == recorded
    assert isinstance(net, NetworkBase) and not net.training and not model.training
    assert 0.0 <= config["min_probability"] < 1.0


@pytest.mark.slow
def test_the_shipped_policy_predicts_a_path_inside_the_image(real_image):
    """The side checkpoint through the perception system, as the episodes run it."""
    perception = DmpPerception.FromCheckpoint(CHECKPOINTS / SIDE[0])
    _path_inside_the_image(perception.Predict(real_image, view=VIEW, fx=INTRINSICS[0]))


@pytest.mark.slow
@pytest.mark.parametrize("name", GRASP)
def test_the_grasp_checkpoint_finds_its_target_and_predicts_a_grasp_in_the_image(name):
    """On a rendered clutter scene of the test seeds the segmenter finds the target and the
    network's path (x, y) stays in the image, its yaw finite."""
    folder = CHECKPOINTS / name
    assert (folder / MODEL_FILE).stat().st_size <= MAX_BYTES
    policy = load_grasp_checkpoint(folder)
    station = MakeStation(grasp_scenario(GraspSpec(130201, "can")))
    rgb = rgb_array(station.diagram.GetOutputPort("camera.rgb_image").Eval(station.CreateContext()))
    mask = policy.segmenter.target_mask(rgb, "can")
    assert mask is not None and 500 < mask.sum() < 20000
    weights = policy.Perception().Predict(rgb, "can")
    assert weights.shape == (3, 10)
    path = decode(weights, np.linspace(0.0, 1.0, 50))
    assert path[:2].min() >= 0.0 and path[:2].max() <= 1.0
    assert np.all(np.isfinite(path[2]))
