"""HIL-SERL Flax ResNet-10 conversion, checked against an independent NumPy forward pass that
follows Flax conventions (NHWC, HWIO kernels, explicit (3, 3) stem padding, SAME elsewhere,
GroupNorm with 4 groups and eps 1e-5)."""

import pickle

import numpy as np
import pytest
import torch
from numpy.lib.stride_tricks import sliding_window_view

from pakt_rl.agent.encoders import FrozenEncoder, ResNet10
from pakt_rl.data.convert import convert_flax_params, main

WIDTHS = (64, 128, 256, 512)


def flax_tree(seed=0):
    rng = np.random.default_rng(seed)
    conv = lambda k, cin, cout: rng.normal(0, np.sqrt(2 / (k * k * cin)), (k, k, cin, cout)).astype(np.float32)  # noqa: E731
    norm = lambda c: {"scale": rng.normal(1, 0.1, c).astype(np.float32),  # noqa: E731
                      "bias": rng.normal(0, 0.1, c).astype(np.float32)}
    tree = {"conv_init": {"kernel": conv(7, 3, 64)}, "norm_init": norm(64)}
    cin = 64
    for i, w in enumerate(WIDTHS):
        block = {"Conv_0": {"kernel": conv(3, cin, w)}, "MyGroupNorm_0": norm(w),
                 "Conv_1": {"kernel": conv(3, w, w)}, "MyGroupNorm_1": norm(w)}
        if i > 0:
            block.update(conv_proj={"kernel": conv(1, cin, w)}, norm_proj=norm(w))
        tree[f"ResNetBlock_{i}"] = block
        cin = w
    return tree


def same_pad(size, k, s):
    out = -(-size // s)
    total = max((out - 1) * s + k - size, 0)
    return total // 2, total - total // 2


def conv(x, kernel, stride, pad=None):
    k = kernel.shape[0]
    pads = pad or (same_pad(x.shape[1], k, stride), same_pad(x.shape[2], k, stride))
    x = np.pad(x, ((0, 0), pads[0], pads[1], (0, 0)))
    patches = sliding_window_view(x, (k, k), axis=(1, 2))[:, ::stride, ::stride]  # B, H, W, C, k, k
    return np.einsum("bhwcij,ijco->bhwo", patches, kernel)


def group_norm(x, p, groups=4, eps=1e-5):
    b, h, w, c = x.shape
    g = x.reshape(b, h, w, groups, c // groups)
    mean = g.mean(axis=(1, 2, 4), keepdims=True)
    var = g.var(axis=(1, 2, 4), keepdims=True)
    return ((g - mean) / np.sqrt(var + eps)).reshape(x.shape) * p["scale"] + p["bias"]


def flax_resnet10(tree, images):
    relu = lambda v: np.maximum(v, 0)  # noqa: E731
    x = (images.astype(np.float64) / 255.0 - [0.485, 0.456, 0.406]) / [0.229, 0.224, 0.225]
    x = relu(group_norm(conv(x, tree["conv_init"]["kernel"], 2, pad=((3, 3), (3, 3))), tree["norm_init"]))
    pads = (same_pad(x.shape[1], 3, 2), same_pad(x.shape[2], 3, 2))
    x = np.pad(x, ((0, 0), pads[0], pads[1], (0, 0)), constant_values=-np.inf)
    x = sliding_window_view(x, (3, 3), axis=(1, 2))[:, ::2, ::2].max(axis=(-1, -2))
    for i in range(4):
        p, stride = tree[f"ResNetBlock_{i}"], 1 if i == 0 else 2
        y = relu(group_norm(conv(x, p["Conv_0"]["kernel"], stride), p["MyGroupNorm_0"]))
        y = group_norm(conv(y, p["Conv_1"]["kernel"], 1), p["MyGroupNorm_1"])
        residual = group_norm(conv(x, p["conv_proj"]["kernel"], stride), p["norm_proj"]) if i > 0 else x
        x = relu(residual + y)
    return x  # B, h, w, 512


def test_converted_weights_reproduce_the_flax_forward_pass():
    tree = flax_tree()
    net = ResNet10()
    net.load_state_dict(convert_flax_params({"params": tree}))
    images = np.random.default_rng(1).integers(0, 256, (2, 64, 64, 3), dtype=np.uint8)
    expected = flax_resnet10(tree, images).transpose(0, 3, 1, 2)
    with torch.no_grad():
        got = net(torch.from_numpy(images)).double().numpy()
    assert got.shape == (2, 512, 2, 2)
    np.testing.assert_allclose(got, expected, rtol=1e-3, atol=1e-3 * np.abs(expected).max())


def test_conversion_command_writes_safetensors_the_encoder_loads(tmp_path):
    tree = flax_tree(seed=2)
    with (tmp_path / "resnet10_params.pkl").open("wb") as f:
        pickle.dump(tree, f)
    out = tmp_path / "r10.safetensors"
    main([str(tmp_path / "resnet10_params.pkl"), "--out", str(out)])
    encoder = FrozenEncoder(str(out))
    reference = ResNet10()
    reference.load_state_dict(convert_flax_params(tree))
    x = torch.randint(0, 256, (1, 64, 64, 3), dtype=torch.uint8)
    torch.testing.assert_close(encoder(x), reference(x))


def test_conversion_rejects_a_tree_that_is_not_resnet10():
    tree = flax_tree()
    del tree["ResNetBlock_3"]["conv_proj"]
    with pytest.raises(ValueError, match="missing.*ResNetBlock_3/conv_proj/kernel"):
        convert_flax_params(tree)
    tree = flax_tree()
    tree["conv_init"]["kernel"] = tree["conv_init"]["kernel"][:5]
    with pytest.raises(ValueError, match="conv_init/kernel: shape"):
        convert_flax_params(tree)
