import pytest
import torch

from pakt_rl.agent.encoders import (
    FrozenEncoder,
    ResNet10,
    SpatialLearnedEmbeddings,
    batch_last,
    load_encoder_weights,
    random_crop,
    same_padding,
)


def test_flax_same_padding_is_asymmetric_for_stride_two():
    assert same_padding(128, 3, 2) == (0, 1)  # PyTorch's padding=1 would be (1, 1)
    assert same_padding(128, 7, 2) == (2, 3)
    assert same_padding(32, 3, 1) == (1, 1)


def test_resnet10_pre_pooling_map_is_512_by_4_by_4_at_128_input():
    net = ResNet10()
    images = torch.randint(0, 256, (2, 128, 128, 3), dtype=torch.uint8)
    fmap = net(images)
    assert fmap.shape == (2, 512, 4, 4)
    assert sum(p.numel() for p in net.parameters()) == pytest.approx(4.9e6, rel=0.05)  # ResNet-10


def test_frozen_encoder_gets_no_gradients_and_warns_without_weights(tmp_path):
    with pytest.warns(UserWarning, match="RANDOMLY initialized"):
        enc = FrozenEncoder()
    enc.train()
    assert not enc.training and not any(p.requires_grad for p in enc.parameters())
    pool = SpatialLearnedEmbeddings(512, 4, 4)
    out = pool(enc(torch.rand(3, 128, 128, 3)))
    out.sum().backward()
    assert out.shape == (3, 256) and pool.kernel.grad is not None
    assert all(p.grad is None for p in enc.parameters())
    # A saved state dict round-trips; a wrong one is refused with the offending keys.
    torch.save(enc.net.state_dict(), tmp_path / "w.pt")
    other = FrozenEncoder(weights=str(tmp_path / "w.pt"))
    x = torch.rand(1, 128, 128, 3)
    torch.testing.assert_close(other(x), enc(x))
    torch.save({"nope": torch.zeros(1)}, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="unexpected keys"):
        load_encoder_weights(ResNet10(), tmp_path / "bad.pt")


def test_random_crop_shifts_by_at_most_the_padding_and_is_seeded():
    g = torch.Generator().manual_seed(0)
    images = torch.zeros(16, 32, 32, 3, dtype=torch.uint8)
    images[:, 16, 16] = 255  # one bright pixel
    out = random_crop(images, 4, g)
    assert out.shape == images.shape and out.dtype == torch.uint8
    ys, xs = torch.nonzero(out[..., 0] == 255, as_tuple=True)[1:]
    assert ((ys - 16).abs() <= 4).all() and ((xs - 16).abs() <= 4).all()
    assert len({(int(y), int(x)) for y, x in zip(ys, xs)}) > 1  # different shifts per image
    again = random_crop(images, 4, torch.Generator().manual_seed(0))
    assert torch.equal(out, again)


def _embeddings_by_definition(pool: SpatialLearnedEmbeddings, x: torch.Tensor) -> torch.Tensor:
    """``f[b, c, k] = sum_{h,w} x[b, c, h, w] W[c, h, w, k]`` written out, flattened (c, k), then the head."""
    return pool.head(torch.einsum("bchw,chwk->bck", x, pool.kernel).flatten(1))


@pytest.mark.parametrize("layout", ["contiguous", "batch_last"])
def test_spatial_embeddings_equal_their_definition_in_value_and_gradient(layout):
    torch.manual_seed(0)
    pool = SpatialLearnedEmbeddings(64, 4, 4, num_features=8, bottleneck=32)
    maps = torch.randn(16, 2, 64, 4, 4).half()
    x = batch_last(maps)[:, 1] if layout == "batch_last" else maps[:, 1].float()
    out = pool(x)
    grads = torch.autograd.grad(out.square().sum(), list(pool.parameters()))
    ref = _embeddings_by_definition(pool, maps[:, 1].float())
    ref_grads = torch.autograd.grad(ref.square().sum(), list(pool.parameters()))
    torch.testing.assert_close(out, ref, rtol=1e-5, atol=1e-5)
    for g, r in zip(grads, ref_grads):
        torch.testing.assert_close(g, r, rtol=1e-4, atol=1e-5)


def test_batch_last_keeps_values_and_shape_and_lays_the_batch_out_last():
    maps = torch.randn(5, 2, 8, 3, 3).half()
    out = batch_last(maps)
    assert out.shape == maps.shape and out.dtype == torch.float32
    torch.testing.assert_close(out, maps.float(), rtol=0, atol=0)
    assert out.permute(1, 2, 3, 4, 0).is_contiguous()  # memory (n_cam, C, h, w, B)
    # Each camera's (C, h*w, B) operand is then a view, not a copy.
    per_channel = out[:, 1].permute(1, 2, 3, 0).reshape(8, 9, 5)
    assert per_channel.data_ptr() == out[:, 1].permute(1, 2, 3, 0).data_ptr()
