"""The batched torch decoder (learned/dmp_torch.py) against the numpy one."""

import numpy as np
import pytest
import torch

from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.system import dmp_path
from rgb2dmp.system.errors import InputError


@pytest.mark.parametrize("n_kernels,n_points", [(2, 5), (10, 4000), (25, 100)])
def test_torch_decoder_equals_numpy_decode(n_kernels, n_points):
    rng = np.random.default_rng(n_kernels)
    w = rng.normal(size=(4, 2, n_kernels))
    s = np.linspace(0.0, 1.0, n_points)
    decoder = DmpDecoder(n_kernels, n_points)
    # The kernel buffer is float32 (the network's precision): agreement is to single precision
    # (relative 1e-6 of the weights' scale), in float64 and in float32 arithmetic.
    out = decoder(torch.as_tensor(w)).numpy()
    assert out.shape == (4, 2, n_points)
    expected = np.stack([dmp_path.decode(w[b], s) for b in range(4)])
    scale = np.abs(w).max()
    np.testing.assert_allclose(out, expected, atol=1e-6 * scale, rtol=0)
    out32 = decoder(torch.as_tensor(w, dtype=torch.float32))
    assert out32.dtype == torch.float32
    np.testing.assert_allclose(out32.numpy(), expected, atol=1e-5 * scale, rtol=0)


def test_torch_decoder_uses_the_kernel_width_factor():
    w = np.random.default_rng(1).normal(size=(1, 2, 8))
    s = np.linspace(0.0, 1.0, 50)
    out = DmpDecoder(8, 50, kernel_width_factor=0.7)(torch.as_tensor(w))
    np.testing.assert_allclose(out[0].numpy(), dmp_path.decode(w[0], s, 0.7), atol=1e-6)
    assert np.abs(dmp_path.decode(w[0], s, 0.7) - dmp_path.decode(w[0], s)).max() > 1e-2


@pytest.mark.slow  # gradcheck in float64: 6-15 s on 2 shared cores
def test_gradients_flow_to_the_weights():
    torch.manual_seed(0)
    decoder = DmpDecoder(10, 64).double()
    w = torch.randn(3, 2, 10, dtype=torch.float64, requires_grad=True)
    target = torch.randn(3, 2, 64, dtype=torch.float64)
    loss = torch.nn.functional.smooth_l1_loss(decoder(w), target)
    loss.backward()
    assert w.grad is not None and torch.isfinite(w.grad).all() and w.grad.abs().sum() > 0
    # d(sum y) / dW = sum over points of phi: check the chain rule exactly.
    w.grad = None
    decoder(w).sum().backward()
    phi = dmp_path.kernel_matrix(np.linspace(0.0, 1.0, 64), 10)
    np.testing.assert_allclose(
        w.grad.numpy(), np.broadcast_to(phi.sum(axis=1), (3, 2, 10)), rtol=1e-6
    )
    assert torch.autograd.gradcheck(decoder, (w.detach().requires_grad_(),))


@pytest.mark.parametrize("shape", [(2, 10), (3, 2, 9), (1, 3, 2, 10)])
def test_bad_weight_shape_is_a_value_error_naming_weights(shape):
    with pytest.raises(ValueError, match="weights"):
        DmpDecoder(10, 20)(torch.zeros(shape))


def test_a_transposed_weight_batch_and_a_one_point_path_are_refused():
    with pytest.raises(InputError, match=r"n_dofs <= n_kernels; got \(10, 2\)"):
        DmpDecoder(2, 20)(torch.zeros(4, 10, 2))  # (B, K, n) read as 10 DoFs of 2 kernels
    assert DmpDecoder(2, 20)(torch.zeros(4, 2, 2)).shape == (4, 2, 20)
    with pytest.raises(InputError, match="n_points"):
        DmpDecoder(10, 1)
