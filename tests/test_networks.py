"""Shapes and input handling of Resnet-DMP and VIMEDNet, the DMP loss and the RMSE metric."""

import warnings

import numpy as np
import pytest
import torch

from rgb2dmp.learned import cpu_info
from rgb2dmp.learned.checkpoint import model_config, save_checkpoint
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.learned.losses import dmp_loss, path_rmse_px
from rgb2dmp.learned.resnet_dmp import ResnetDmp, resnet18_dmp
from rgb2dmp.learned.view_head import select_side
from rgb2dmp.learned.vimednet import MIN_INPUT_SIZE, VimedNet, vimednet
from rgb2dmp.system.dmp_path import kernel_matrix


def test_resnet_dmp_shapes_and_uint8_equals_float():
    torch.manual_seed(0)
    model = resnet18_dmp().eval()
    assert isinstance(model, ResnetDmp)
    x = torch.randint(0, 256, (2, 3, 48, 48), dtype=torch.uint8)
    with torch.no_grad():
        w_u8 = model(x)
        w_float = model(x.float() / 255.0)
    assert w_u8.shape == (2, 2, 10)
    torch.testing.assert_close(w_u8, w_float)


def test_resnet_dmp_mask_channel_and_yaw():
    model = resnet18_dmp(n_dofs=3, n_kernels=8, in_channels=4).eval()
    with torch.no_grad():
        w = model(torch.rand(1, 4, 40, 40))
    assert w.shape == (1, 3, 8)
    with pytest.raises(ValueError, match="channels"):
        model(torch.rand(1, 3, 40, 40))


def test_resnet_dmp_channels_last_same_output():
    torch.manual_seed(1)
    model = resnet18_dmp().eval()
    x = torch.randint(0, 256, (1, 3, 40, 40), dtype=torch.uint8)
    with torch.no_grad():
        ref = model(x)
        fast = model.use_channels_last()(x)
    torch.testing.assert_close(ref, fast, atol=1e-4, rtol=1e-4)


@pytest.mark.parametrize("make, size", [(resnet18_dmp, 64), (vimednet, MIN_INPUT_SIZE)])
def test_bfloat16_trunk_keeps_float32_heads_and_stays_close(make, size):
    torch.manual_seed(2)
    model = make().eval()
    x = torch.randint(0, 256, (2, 3, size, size), dtype=torch.uint8)
    with torch.no_grad():
        ref = model(x)
        mixed = model.use_bfloat16_trunk()(x)
        back = model.use_bfloat16_trunk(False)(x)
    assert mixed.dtype == torch.float32
    assert not torch.equal(mixed, ref)  # the trunk really ran in bfloat16
    torch.testing.assert_close(mixed, ref, atol=0.05, rtol=0.05)
    torch.testing.assert_close(back, ref, rtol=0, atol=0)


@pytest.mark.parametrize("units, warns", [([], True), (["amx_bf16"], False), (None, False)])
def test_a_bfloat16_trunk_on_a_cpu_without_bfloat16_units_warns(monkeypatch, units, warns):
    monkeypatch.setattr(cpu_info, "cpu_bfloat16_units", lambda: units)
    model = resnet18_dmp().eval().use_bfloat16_trunk()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with torch.no_grad():
            model(torch.rand(1, 3, 40, 40))
    slow = [w for w in caught if "without AMX or AVX512-BF16" in str(w.message)]
    assert len(slow) == int(warns)


def test_cpu_description_names_the_bfloat16_units(monkeypatch):
    monkeypatch.setattr(cpu_info, "_cpuinfo", lambda: ("Some CPU", frozenset({"avx2", "amx_bf16"})))
    assert cpu_info.cpu_bfloat16_units() == ["amx_bf16"]
    assert cpu_info.cpu_description().startswith("Some CPU (torch ")
    assert cpu_info.cpu_description().endswith("bfloat16 units: amx_bf16)")
    monkeypatch.setattr(cpu_info, "_cpuinfo", lambda: ("", frozenset()))
    assert cpu_info.cpu_bfloat16_units() is None
    assert cpu_info.cpu_description().endswith("bfloat16 units: unknown)")


def _with_random_batchnorm_statistics(model):
    gen = torch.Generator().manual_seed(3)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            n = m.num_features
            m.running_mean.copy_(0.2 * torch.randn(n, generator=gen))
            m.running_var.copy_(0.5 + torch.rand(n, generator=gen))
            m.weight.data.copy_(1.0 + 0.2 * torch.randn(n, generator=gen))
            m.bias.data.copy_(0.1 * torch.randn(n, generator=gen))
    return model.eval()


@pytest.mark.parametrize("make, size", [(resnet18_dmp, 64), (vimednet, MIN_INPUT_SIZE)])
def test_inference_copy_folds_batchnorm_and_leaves_the_network_alone(make, size, tmp_path):
    torch.manual_seed(4)
    model = _with_random_batchnorm_statistics(make())
    x = torch.randint(0, 256, (2, 3, size, size), dtype=torch.uint8)
    with torch.no_grad():
        ref = model(x)
        folded = model.inference_copy(bfloat16=False)
        fast = model.inference_copy()
        torch.testing.assert_close(folded(x), ref, atol=1e-4, rtol=1e-4)  # exact up to rounding
        torch.testing.assert_close(fast(x), ref, atol=0.05, rtol=0.05)
        torch.testing.assert_close(model(x), ref, rtol=0, atol=0)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fast.modules())
    assert not model.channels_last and not model.bfloat16_trunk and not model.inference_only
    with pytest.raises(ValueError, match="inference copy"):
        fast.train()
    config = model_config(make.__name__, input_size=size)
    with pytest.raises(ValueError, match="inference copy"):
        save_checkpoint(tmp_path / "ckpt", fast, config)


def test_fold_batchnorm_needs_eval_mode():
    with pytest.raises(ValueError, match="eval mode"):
        resnet18_dmp().train().fold_batchnorm()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_dofs": 4}, "n_dofs"),
        ({"in_channels": 2}, "in_channels"),
        ({"n_kernels": 1}, "n_kernels"),
    ],
)
def test_resnet_dmp_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ResnetDmp(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match", [({"n_dofs": 1}, "n_dofs"), ({"n_kernels": 2.5}, "n_kernels")]
)
def test_vimednet_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VimedNet(**kwargs)


def test_set_output_bias_starts_at_the_given_weights():
    model = resnet18_dmp(n_kernels=6)
    target = torch.rand(2, 6)
    model.set_output_bias(target)
    torch.nn.init.zeros_(model.head.weight)
    with torch.no_grad():
        w = model.eval()(torch.zeros(1, 3, 32, 32, dtype=torch.uint8))
    torch.testing.assert_close(w[0], target)
    with pytest.raises(ValueError, match="shape"):
        model.set_output_bias(torch.zeros(3, 6))


def test_vimednet_shapes_gray_and_rgb():
    torch.manual_seed(0)
    model = vimednet().eval()
    assert isinstance(model, VimedNet)
    gray = torch.randint(0, 256, (2, 1, MIN_INPUT_SIZE, MIN_INPUT_SIZE), dtype=torch.uint8)
    with torch.no_grad():
        assert model(gray).shape == (2, 2, 10)
        assert model(torch.rand(1, 3, 256, 256)).shape == (1, 2, 10)
    with pytest.raises(ValueError, match=">= 240"):
        model(torch.zeros(1, 1, 200, 200))
    assert vimednet(n_dofs=3, n_kernels=5)(torch.zeros(1, 1, 240, 240)).shape == (1, 3, 5)


def test_dmp_loss_is_zero_on_its_own_path_and_positive_elsewhere():
    decoder = DmpDecoder(10, 50)
    w = torch.rand(3, 2, 10)
    path = decoder(w)
    assert float(dmp_loss(w, path, decoder)) == 0.0
    assert float(dmp_loss(w + 0.01, path, decoder)) > 0.0


def test_path_rmse_px_in_pixels_of_640x480():
    path = torch.rand(2, 2, 50)
    shifted = path.clone()
    shifted[:, 0] += 3.0 / 640.0  # 3 px in x
    shifted[:, 1] += 4.0 / 480.0  # 4 px in y
    torch.testing.assert_close(path_rmse_px(shifted, path), torch.full((2,), 5.0))


@pytest.mark.parametrize("make,size", [(resnet18_dmp, 64), (vimednet, MIN_INPUT_SIZE)])
def test_two_sided_networks_return_the_path_of_the_side_they_choose(make, size):
    torch.manual_seed(0)
    net = make(n_view_features=3).eval()
    net.view_head.init_other_as_mirror(net.head)
    channels = 3 if make is resnet18_dmp else 1
    x = torch.randint(0, 256, (2, channels, size, size), dtype=torch.uint8)
    view = torch.tensor([[0.3, 0.5, 0.6], [0.7, 0.4, 0.9]])
    with torch.no_grad():
        right, left, logit = net.forward_sides(x, view)
        torch.testing.assert_close(net(x, view), select_side(right, left, logit))
        # The left path starts as the right one mirrored about its start's vertical.
        phi = torch.tensor(kernel_matrix(np.linspace(0, 1, 7), 10), dtype=torch.float32)
        r, lf = right @ phi, left @ phi
        torch.testing.assert_close(lf[:, 0], 2 * r[:, 0, :1] - r[:, 0], atol=1e-5, rtol=0)
        torch.testing.assert_close(lf[:, 1], r[:, 1], atol=1e-6, rtol=0)
        # The side depends on the view: force it through the last layer's bias.
        net.view_head.side[2].bias.fill_(50.0)
        torch.testing.assert_close(net(x, view), left)
        net.view_head.side[2].bias.fill_(-50.0)
        torch.testing.assert_close(net(x, view), right)
    with pytest.raises(ValueError, match="conditioned on the camera's viewpoint"):
        net(x)
    with pytest.raises(ValueError, match="takes no view features"):
        make()(x, view)
    with pytest.raises(ValueError, match=r"view must have shape \(2, 3\)"):
        net(x, view[:, :2])
    with pytest.raises(ValueError, match="non-finite"):
        net(x, torch.full((2, 3), float("nan")))
    with pytest.raises(ValueError, match="n_view_features must be 0 or 3"):
        make(n_view_features=2)
