"""The perception LeafSystem in a Diagram: same weights as the network, once per new image."""

import numpy as np
import pytest
import torch
from helpers import rgba_image, untrained_checkpoint
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageGrey8U

from rgb2dmp.learned.checkpoint import load_checkpoint
from rgb2dmp.learned.perception import DmpPerception, _axis_affine, network_input
from rgb2dmp.system.dmp_path import kernel_matrix
from rgb2dmp.system.viewpoint import view_features


def _picture(seed, height=480, width=640):
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (height // 40, width // 40, 3), dtype=np.uint8)
    return np.kron(small, np.ones((40, 40, 1), np.uint8))


@pytest.fixture(scope="module")
def diagram(tmp_path_factory):
    folder = untrained_checkpoint(tmp_path_factory.mktemp("ckpt") / "rgb")
    builder = DiagramBuilder()
    perception = builder.AddNamedSystem("perception", DmpPerception.FromCheckpoint(folder))
    builder.ExportInput(perception.get_input_port(0), "camera.rgb_image")
    builder.ExportOutput(perception.GetOutputPort("weights"), "perception.weights")
    builder.ExportOutput(perception.GetOutputPort("path_xy"), "perception.path_xy")
    return builder.Build(), perception


def test_diagram_outputs_the_networks_weights_and_path(diagram):
    d, perception = diagram
    context = d.CreateDefaultContext()
    rgb = _picture(1)
    d.GetInputPort("camera.rgb_image").FixValue(context, rgba_image(rgb))
    weights = d.GetOutputPort("perception.weights").Eval(context)
    path = d.GetOutputPort("perception.path_xy").Eval(context)
    model = perception.network
    with torch.no_grad():
        direct = model(network_input(rgb, perception.config))[0].numpy()
    np.testing.assert_allclose(weights, direct.reshape(-1), atol=1e-6)
    phi = kernel_matrix(np.linspace(0, 1, 50), 6)
    np.testing.assert_allclose(path, (direct @ phi).reshape(-1), atol=1e-6)


def test_fast_inference_stays_close_to_the_network(tmp_path):
    model, config = load_checkpoint(untrained_checkpoint(tmp_path / "rgb"))
    fast = DmpPerception(model, config, inference="folded-bfloat16")
    context = fast.CreateDefaultContext()
    rgb = _picture(2)
    fast.get_color_image_input_port().FixValue(context, rgba_image(rgb))
    weights = fast.GetOutputPort("weights").Eval(context)
    with torch.no_grad():
        direct = model(network_input(rgb, config))[0].numpy().reshape(-1)
    assert not np.array_equal(weights, direct)  # it ran the bfloat16 copy
    np.testing.assert_allclose(weights, direct, atol=0.02)
    assert not model.inference_only and not model.bfloat16_trunk  # the network is left alone
    folded = DmpPerception(model, config, inference="folded")
    context = folded.CreateDefaultContext()
    folded.get_color_image_input_port().FixValue(context, rgba_image(rgb))
    np.testing.assert_allclose(folded.GetOutputPort("weights").Eval(context), direct, atol=1e-5)
    with pytest.raises(ValueError, match="inference mode"):
        DmpPerception(model, config, inference="fast")


def test_network_runs_once_per_new_image(diagram):
    d, perception = diagram
    context = d.CreateDefaultContext()
    port = d.GetInputPort("camera.rgb_image")
    port.FixValue(context, rgba_image(_picture(2)))
    start = perception.num_network_evaluations
    first = d.GetOutputPort("perception.weights").Eval(context).copy()
    d.GetOutputPort("perception.path_xy").Eval(context)
    d.GetOutputPort("perception.weights").Eval(context)
    assert perception.num_network_evaluations == start + 1
    port.FixValue(context, rgba_image(_picture(2)))  # a new value with the same pixels
    np.testing.assert_array_equal(d.GetOutputPort("perception.weights").Eval(context), first)
    assert perception.num_network_evaluations == start + 1
    port.FixValue(context, rgba_image(_picture(3)))
    d.GetOutputPort("perception.path_xy").Eval(context)
    assert perception.num_network_evaluations == start + 2


def test_any_image_size_maps_into_its_own_normalised_coordinates(diagram):
    _, perception = diagram
    config = perception.config
    scale, offset = _axis_affine(config, 480, 640)
    np.testing.assert_allclose(scale, [1, 1], atol=1e-12)
    np.testing.assert_allclose(offset, [0, 0], atol=1e-12)
    # A square image is the 480 x 480 centre crop itself: x in [80, 560] of 640 -> [0, 480].
    scale, offset = _axis_affine(config, 480, 480)
    np.testing.assert_allclose(scale, [640 / 480, 1], atol=1e-9)
    np.testing.assert_allclose(offset, [-80 / 480, 0], atol=1e-9)
    # The same scene at twice the resolution predicts the same normalised path.
    rgb = _picture(4)
    big = np.kron(rgb, np.ones((2, 2, 1), np.uint8))
    np.testing.assert_allclose(perception.Predict(big), perception.Predict(rgb), atol=1e-3)


def test_mask_input_for_four_channel_checkpoints(tmp_path):
    system = DmpPerception.FromCheckpoint(untrained_checkpoint(tmp_path / "mask", in_channels=4))
    context = system.CreateDefaultContext()
    rgb = _picture(5)
    mask = ImageGrey8U(640, 480)
    mask.mutable_data[200:300, 300:400, 0] = 255
    system.get_color_image_input_port().FixValue(context, rgba_image(rgb))
    system.get_mask_input_port().FixValue(context, mask)
    with_mask = system.GetOutputPort("weights").Eval(context).copy()
    mask.mutable_data[:] = 0
    system.get_mask_input_port().FixValue(context, mask)
    assert not np.allclose(system.GetOutputPort("weights").Eval(context), with_mask)
    assert system.num_network_evaluations == 2


def test_wrong_checkpoints_fail_clearly(tmp_path):
    folder = untrained_checkpoint(tmp_path / "bad")
    (folder / "model.safetensors").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="not a readable safetensors"):
        DmpPerception.FromCheckpoint(folder)
    with pytest.raises(ValueError, match="does not exist"):
        DmpPerception.FromCheckpoint(tmp_path / "missing")
    rgb_only = untrained_checkpoint(tmp_path / "rgb")
    with pytest.raises(ValueError, match="takes no mask"):
        DmpPerception.FromCheckpoint(rgb_only).get_mask_input_port()


def test_view_conditioned_checkpoints_take_the_camera_pose_and_task_plane(tmp_path):
    folder = untrained_checkpoint(tmp_path / "view", n_view_features=3)
    model, config = load_checkpoint(folder)
    with torch.no_grad():  # a side classifier that sweeps left when the foot is right of centre
        side = model.view_head.side
        side[0].weight.zero_(), side[0].bias.zero_(), side[2].weight.zero_(), side[2].bias.zero_()
        side[0].weight[0, 2], side[0].weight[1, 2] = 1.0, -1.0  # inputs: start x, y, then view
        side[2].weight[0, 0], side[2].weight[0, 1] = 1.0, -1.0
    builder = DiagramBuilder()
    perception = builder.AddNamedSystem("perception", DmpPerception(model, config))
    for name in ("color_image", "X_WC", "camera_intrinsics", "task_plane"):
        builder.ExportInput(perception.GetInputPort(name), name)
    builder.ExportOutput(perception.GetOutputPort("weights"), "weights")
    d = builder.Build()
    context = d.CreateDefaultContext()
    rgb = _picture(6)
    plane = np.array([-0.05, 0.0, 1.0, -1.0, 0.0, 0.0])
    d.GetInputPort("color_image").FixValue(context, rgba_image(rgb))
    d.GetInputPort("task_plane").FixValue(context, plane)
    intrinsics = np.array([615.0, 615.0, 319.5, 239.5])
    d.GetInputPort("camera_intrinsics").FixValue(context, intrinsics)
    weights = []
    for yaw in (0.1, -0.1):
        # Drake's camera frame looking along +x, turned about world z.
        X_WC = RigidTransform(RollPitchYaw(-np.pi / 2, 0, -np.pi / 2 + yaw), [-0.7, 0.07 * yaw, 1])
        d.GetInputPort("X_WC").FixValue(context, X_WC)
        w = d.GetOutputPort("weights").Eval(context).copy()
        view = view_features(X_WC, intrinsics, (640, 480), plane[:3], plane[3:])
        with torch.no_grad():
            x = network_input(rgb, config)
            direct = model(x, torch.tensor(view, dtype=torch.float32)[None])[0].numpy()
        np.testing.assert_allclose(w, direct.reshape(-1), atol=1e-6)
        weights.append(w)
    assert not np.allclose(weights[0], weights[1])
    assert perception.num_network_evaluations == 2
    with pytest.raises(ValueError, match=r"view must have shape \(3,\)"):
        perception.Predict(rgb)
    with pytest.raises(ValueError, match="takes no camera pose"):
        DmpPerception.FromCheckpoint(untrained_checkpoint(tmp_path / "rgb")).get_X_WC_input_port()
