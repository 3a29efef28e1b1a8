import copy
import math

import numpy as np
import pytest
import torch

from roadside.config.detect3d import BackboneConfig, LossConfig, Roadside360Variant
from roadside.detect3d.pointpillars.loss import pointpillars_loss, sigmoid_focal_loss, sin_difference
from roadside.detect3d.pointpillars.model import PointPillars, fuse_batchnorm, prepare_for_inference
from roadside.detect3d.pointpillars.ops import build_pillars, pillar_features

VARIANT = Roadside360Variant(point_cloud_range=(-12.8, -12.8, -3.57, 12.8, 12.8, 1.03), pfn_channels=16,
                             backbone=BackboneConfig(layer_nums=(1, 1, 1), num_filters=(16, 16, 32),
                                                     num_upsample_filters=(16, 16, 16)))


def _batch(seed=0, batch=2):
    rng = np.random.default_rng(seed)
    parts, coords = [], []
    for b in range(batch):
        pts = np.column_stack([rng.uniform(-12, 12, (4000, 2)), rng.uniform(-3.5, 1, 4000), rng.random(4000)])
        p = build_pillars(pts, VARIANT.point_cloud_range, VARIANT.voxel_size, 32, 10_000)
        parts.append(p)
        coords.append(np.column_stack([np.full(len(p), b), p.coords]))
    return (torch.from_numpy(np.concatenate([p.points for p in parts])),
            torch.from_numpy(np.concatenate([p.num_points for p in parts]).astype(np.int64)),
            torch.from_numpy(np.concatenate(coords).astype(np.int64)))


def _net(seed=0):
    torch.manual_seed(seed)
    net = PointPillars(VARIANT, num_anchors=4)
    with torch.no_grad():  # non-trivial BatchNorm statistics, so folding them is really tested
        for m in net.modules():
            if isinstance(m, (torch.nn.BatchNorm1d, torch.nn.BatchNorm2d)):
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
    return net.eval()


def test_output_shapes_follow_the_anchor_grid():
    pts, num, coords = _batch()
    with torch.no_grad():
        cls, box, d = _net()(pts, num, coords, 2)
    nx, ny = VARIANT.feature_size
    assert cls.shape == (2, ny * nx * 4) and box.shape == (2, ny * nx * 4, 7) and d.shape == (2, ny * nx * 4, 2)
    assert torch.sigmoid(cls).mean() == pytest.approx(0.01, abs=0.01)  # the focal-loss prior


def test_pfn_equals_the_padded_masked_max():
    pts, num, coords = _batch()
    net = _net()
    with torch.no_grad():
        got = net.pfn(pts, num, coords)
        f = pillar_features(pts, num, coords, VARIANT.point_cloud_range, VARIANT.voxel_size)
        x = torch.relu(net.pfn.norm(net.pfn.linear(f.view(-1, 9)))).view(f.shape[0], f.shape[1], -1)
        mask = torch.arange(f.shape[1])[None, :] < num[:, None]
        ref = x.masked_fill(~mask[..., None], -math.inf).amax(1)
    torch.testing.assert_close(got, ref)
    assert got.shape == (pts.shape[0], 16)


def test_batchnorm_folding_and_the_bf16_fast_path_keep_the_outputs():
    pts, num, coords = _batch(1)
    net = _net(1)
    with torch.no_grad():
        ref = net(pts, num, coords, 2)
        fused = fuse_batchnorm(copy.deepcopy(net))(pts, num, coords, 2)
        fast = prepare_for_inference(copy.deepcopy(net), bf16=True, channels_last=True)(pts, num, coords, 2)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fuse_batchnorm(copy.deepcopy(net)).modules())
    for r, f, q in zip(ref, fused, fast):
        torch.testing.assert_close(f, r, atol=1e-4, rtol=1e-4)
        assert q.dtype == torch.float32
        assert float((q - r).abs().max()) < 0.05 * float(r.abs().max()) + 0.05


def test_focal_loss_and_sine_difference():
    logits, target = torch.tensor([2.0, -1.0]), torch.tensor([1.0, 0.0])
    p = torch.sigmoid(logits)
    expect = torch.stack([-0.25 * (1 - p[0]) ** 2 * torch.log(p[0]), -0.75 * p[1] ** 2 * torch.log(1 - p[1])])
    torch.testing.assert_close(sigmoid_focal_loss(logits, target, 0.25, 2.0), expect)
    a = torch.tensor([[0, 0, 0, 0, 0, 0, 0.4]])
    pa, pb = sin_difference(a, a + torch.tensor([[0, 0, 0, 0, 0, 0, math.pi]]))
    assert float((pa - pb).abs().max()) < 1e-6  # a half turn costs no box loss


def test_loss_decreases_with_training():
    pts, num, coords = _batch(2, batch=1)
    torch.manual_seed(0)
    net = PointPillars(VARIANT, num_anchors=4).train()
    k_a = VARIANT.feature_size[0] * VARIANT.feature_size[1] * 4
    rng = np.random.default_rng(0)
    labels = torch.zeros(1, k_a, dtype=torch.int8)
    pos = torch.from_numpy(rng.choice(k_a, 40, replace=False))
    labels[0, pos] = 1
    box_t = torch.from_numpy(rng.normal(0, 0.3, (40, 7)).astype(np.float32))
    dir_t = torch.from_numpy(rng.integers(0, 2, 40))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    losses = []
    for _ in range(15):
        cls, box, d = net(pts, num, coords, 1)
        parts = pointpillars_loss(cls, box, d, labels, pos, box_t, dir_t, LossConfig())
        opt.zero_grad()
        parts.total.backward()
        opt.step()
        losses.append(float(parts.total.detach()))
    assert parts.num_pos == 40
    assert losses[-1] < 0.7 * losses[0]
