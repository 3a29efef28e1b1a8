"""The PointPillars network: Pillar Feature Net, scatter to a pseudo-image, 2D backbone + neck, SSD head.

Shapes (B sweeps, P pillars over the batch, N points per pillar, C = ``pfn_channels``, ``(ny, nx)``
the pillar grid, ``(H, W) = (ny, nx) / out_stride`` the head's grid, A anchors per cell)::

    points (P, N, 4) --9 features--> (P, N, 9) --Linear+BN+ReLU, max over N--> (P, C)
    --scatter--> (B, C, ny, nx) --backbone+neck--> (B, sum(upsample filters), H, W)
    --1x1 convs--> cls (B, H*W*A), box (B, H*W*A, 7), dir (B, H*W*A, 2)

The flattened outputs follow ``AnchorGrid.flat``: row-major over ``(H, W, A)``.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval, fuse_linear_bn_eval

from roadside.config.detect3d import PillarsVariant
from roadside.detect3d.pointpillars.ops import pillar_features, scatter_to_bev

# BatchNorm as OpenPCDet (eps 1e-3) but with PyTorch's momentum 0.1: short CPU budgets (a few thousand
# steps) need running statistics that settle in tens of steps, or eval mode diverges from training.
_BN = {"eps": 1e-3, "momentum": 0.1}


class PillarFeatureNet(nn.Module):
    """One simplified PointNet layer: Linear(9 -> C) + BatchNorm + ReLU per point, max over the pillar.

    Only the real points of each pillar go through the layer (the padding is skipped, not zeroed
    after the fact), and the max is a scatter-max over them: the result equals the padded tensor's
    masked max, at a fraction of the memory traffic when most pillars hold a few points, and the
    BatchNorm statistics are those of real points. It runs in float32 even under autocast:
    coordinates of 50 m in bfloat16 would keep only ~0.2 m of precision.
    """

    def __init__(self, variant: PillarsVariant):
        super().__init__()
        self.point_cloud_range = tuple(float(v) for v in variant.point_cloud_range)
        self.voxel_size = tuple(float(v) for v in variant.voxel_size)
        self.linear = nn.Linear(9, variant.pfn_channels, bias=False)
        self.norm = nn.BatchNorm1d(variant.pfn_channels, **_BN)

    def forward(self, points: torch.Tensor, num_points: torch.Tensor, coords: torch.Tensor) -> torch.Tensor:
        """``(P, N, 4)``, ``(P,)``, ``(P, 3)`` -> ``(P, C)`` float32 pillar features."""
        with torch.autocast(points.device.type, enabled=False):
            points = points.float()
            p, n, _ = points.shape
            mask = torch.arange(n, device=points.device)[None, :] < num_points[:, None]  # (P, N)
            pillar = torch.arange(p, device=points.device)[:, None].expand(p, n)[mask]  # (M,)
            feats = pillar_features(points, num_points, coords, self.point_cloud_range, self.voxel_size)[mask]
            x = torch.relu(self.norm(self.linear(feats)))  # (M, C), >= 0
            out = x.new_zeros(p, x.shape[1])
            # zeros and non-negative values: the scatter-max over a pillar's points is their max
            return out.scatter_reduce(0, pillar[:, None].expand_as(x), x, reduce="amax", include_self=True)


def _conv(cin: int, cout: int, stride: int) -> list[nn.Module]:
    return [nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False), nn.BatchNorm2d(cout, **_BN), nn.ReLU(inplace=True)]


class Backbone(nn.Module):
    """Top-down blocks at strides 2, 4, 8 and transposed-conv upsampling to one resolution, concatenated."""

    def __init__(self, variant: PillarsVariant):
        super().__init__()
        cfg = variant.backbone
        self.blocks = nn.ModuleList()
        self.deblocks = nn.ModuleList()
        cin = variant.pfn_channels
        for n, stride, cout, up, up_out in zip(cfg.layer_nums, cfg.layer_strides, cfg.num_filters,
                                               cfg.upsample_strides, cfg.num_upsample_filters):
            layers = _conv(cin, cout, stride)
            for _ in range(n):
                layers += _conv(cout, cout, 1)
            self.blocks.append(nn.Sequential(*layers))
            self.deblocks.append(nn.Sequential(nn.ConvTranspose2d(cout, up_out, up, stride=up, bias=False),
                                               nn.BatchNorm2d(up_out, **_BN), nn.ReLU(inplace=True)))
            cin = cout
        self.out_channels = sum(cfg.num_upsample_filters)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        ups = []
        for block, deblock in zip(self.blocks, self.deblocks):
            x = block(x)
            ups.append(deblock(x))
        return torch.cat(ups, dim=1)


class SSDHead(nn.Module):
    """One 1x1 convolution giving, per anchor, a class logit, 7 box deltas and 2 direction logits.

    Output channels are ``[A logits | A x 7 deltas | A x 2 direction logits]``; one convolution
    reads the 384-channel map once instead of three times.
    """

    def __init__(self, in_channels: int, num_anchors: int, prior: float = 0.01):
        super().__init__()
        self.num_anchors = a = num_anchors
        self.conv = nn.Conv2d(in_channels, a * 10, 1)
        with torch.no_grad():
            self.conv.bias.zero_()
            self.conv.bias[:a] = -math.log((1 - prior) / prior)
            self.conv.weight[a:8 * a].normal_(std=0.001)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        b, a = x.shape[0], self.num_anchors
        # NCHW -> NHWC is free for channels-last maps; the flat order is then (H, W, A)
        out = self.conv(x).permute(0, 2, 3, 1).float()
        cls = out[..., :a].reshape(b, -1)
        box = out[..., a:8 * a].reshape(b, -1, 7)
        direction = out[..., 8 * a:].reshape(b, -1, 2)
        return cls, box, direction


class PointPillars(nn.Module):
    """PointPillars for one variant with ``num_anchors`` anchors per head cell.

    >>> from roadside.config.detect3d import BackboneConfig, Roadside360Variant
    >>> v = Roadside360Variant(point_cloud_range=(-12.8, -12.8, -3.57, 12.8, 12.8, 1.03), pfn_channels=8,
    ...                        backbone=BackboneConfig(num_filters=(8, 8, 8), num_upsample_filters=(8, 8, 8)))
    >>> net = PointPillars(v, num_anchors=2).eval()
    >>> pts = torch.zeros(3, 32, 4); pts[:, 0] = torch.tensor([10.0, 0.0, -1.0, 0.5])
    >>> cls, box, d = net(pts, torch.ones(3, dtype=torch.long), torch.tensor([[0, 40, 62], [0, 1, 1], [0, 5, 7]]), 1)
    >>> cls.shape, box.shape, d.shape  # 40 x 40 cells x 2 anchors
    (torch.Size([1, 3200]), torch.Size([1, 3200, 7]), torch.Size([1, 3200, 2]))
    """

    def __init__(self, variant: PillarsVariant, num_anchors: int):
        super().__init__()
        self.nx, self.ny = variant.grid_size
        self.pfn = PillarFeatureNet(variant)
        self.backbone = Backbone(variant)
        self.head = SSDHead(self.backbone.out_channels, num_anchors)

    def forward(self, points: torch.Tensor, num_points: torch.Tensor, coords: torch.Tensor, batch_size: int):
        """Pillars of a batch -> ``cls`` ``(B, K)`` logits, ``box`` ``(B, K, 7)`` deltas, ``dir`` ``(B, K, 2)`` logits.

        Args:
            points: ``(P, N, 4)`` pillar points (lidar frame, metres; zero padded).
            num_points: ``(P,)`` real points per pillar.
            coords: ``(P, 3)`` int ``(batch, iy, ix)``.
            batch_size: B.
        """
        feats = self.pfn(points, num_points, coords)
        weight = self.backbone.blocks[0][0].weight
        device = weight.device.type
        dtype = torch.get_autocast_dtype(device) if torch.is_autocast_enabled(device) else weight.dtype
        image = scatter_to_bev(feats.to(dtype), coords, batch_size, self.nx, self.ny)
        return self.head(self.backbone(image))


def fuse_batchnorm(model: PointPillars) -> PointPillars:
    """Fold every BatchNorm into the layer before it (inference only; the model must be in eval mode).

    Returns the same model, changed in place: each ``BatchNorm`` becomes ``Identity`` and its scale
    and shift move into the preceding linear, convolution or transposed convolution.
    """
    if model.training:
        raise ValueError("fuse_batchnorm needs a model in eval mode")
    pfn = model.pfn
    pfn.linear = fuse_linear_bn_eval(pfn.linear, pfn.norm)
    pfn.norm = nn.Identity()
    for seq in list(model.backbone.blocks) + list(model.backbone.deblocks):
        for i in range(len(seq) - 1):
            if isinstance(seq[i + 1], nn.BatchNorm2d):
                transpose = isinstance(seq[i], nn.ConvTranspose2d)
                seq[i] = fuse_conv_bn_eval(seq[i], seq[i + 1], transpose=transpose)
                seq[i + 1] = nn.Identity()
    return model


def prepare_for_inference(model: PointPillars, bf16: bool, channels_last: bool) -> PointPillars:
    """The CPU fast path: eval mode, BatchNorm folded, backbone and head in bfloat16 and channels-last.

    The Pillar Feature Net stays in float32 (coordinates). Returns the same model, changed in place.
    """
    model.eval()
    fuse_batchnorm(model)
    if channels_last:
        model.backbone.to(memory_format=torch.channels_last)
        model.head.to(memory_format=torch.channels_last)
    if bf16:
        model.backbone.to(torch.bfloat16)
        model.head.to(torch.bfloat16)
    return model
