"""PointPillars losses: sigmoid focal loss, smooth-L1 box loss with the sine yaw difference, direction loss.

``L = (w_cls L_cls + w_box L_box + w_dir L_dir)``, each normalised by the number of positive
anchors in the batch (Lang et al. 2019, Sec. 2.3; weights 1, 2, 0.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from roadside.config.detect3d import LossConfig


def sigmoid_focal_loss(logits: torch.Tensor, targets: torch.Tensor, alpha: float, gamma: float) -> torch.Tensor:
    """Elementwise focal loss ``-alpha_t (1 - p_t)^gamma log p_t`` of logits against 0/1 targets (same shape).

    >>> l = sigmoid_focal_loss(torch.tensor([4.0, -4.0, 0.0]), torch.tensor([1.0, 0.0, 1.0]), 0.25, 2.0)
    >>> bool(l[0] < l[2] and l[1] < l[2])  # confident right answers cost little
    True
    """
    p = torch.sigmoid(logits)
    ce = F.binary_cross_entropy_with_logits(logits, targets, reduction="none")
    p_t = p * targets + (1 - p) * (1 - targets)
    alpha_t = alpha * targets + (1 - alpha) * (1 - targets)
    return alpha_t * (1 - p_t) ** gamma * ce


def sin_difference(pred: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Replace the yaw column (last) of ``(K, 7)`` deltas by ``sin(a) cos(b)`` and ``cos(a) sin(b)``.

    Their difference is ``sin(a - b)``: the smooth-L1 of the pair penalises the yaw error as
    ``|sin(dyaw)|``, zero for a half turn, which the direction classifier resolves (SECOND).
    """
    a, b = pred[:, 6:7], target[:, 6:7]
    return (torch.cat([pred[:, :6], torch.sin(a) * torch.cos(b)], 1),
            torch.cat([target[:, :6], torch.cos(a) * torch.sin(b)], 1))


@dataclass(frozen=True)
class LossParts:
    """The total loss (scalar tensor, with graph) and its parts (floats, for the loss curve)."""

    total: torch.Tensor
    cls: float
    box: float
    dir: float
    num_pos: int


def pointpillars_loss(
    cls_logits: torch.Tensor,
    box_preds: torch.Tensor,
    dir_logits: torch.Tensor,
    labels: torch.Tensor,
    pos_index: torch.Tensor,
    box_targets: torch.Tensor,
    dir_targets: torch.Tensor,
    config: LossConfig,
) -> LossParts:
    """The PointPillars loss of a batch.

    Args:
        cls_logits: ``(B, K_a)`` class logits of all anchors.
        box_preds: ``(B, K_a, 7)`` box deltas.
        dir_logits: ``(B, K_a, 2)`` direction logits.
        labels: ``(B, K_a)`` int: 1 positive, 0 negative, -1 ignored.
        pos_index: ``(K,)`` int64 positive anchors as flat indices into ``B * K_a``.
        box_targets: ``(K, 7)`` encoded boxes of the positives.
        dir_targets: ``(K,)`` direction bins of the positives.
        config: loss weights and focal parameters.
    """
    labels = labels.long()
    num_pos = int(pos_index.numel())
    norm = max(num_pos, 1)
    cared = (labels >= 0).to(cls_logits.dtype)
    focal = sigmoid_focal_loss(cls_logits.float(), (labels == 1).float(), config.focal_alpha, config.focal_gamma)
    l_cls = (focal * cared).sum() / norm
    if num_pos:
        pred = box_preds.reshape(-1, 7)[pos_index].float()
        p, t = sin_difference(pred, box_targets.float())
        l_box = F.smooth_l1_loss(p, t, beta=config.smooth_l1_beta, reduction="sum") / norm
        l_dir = F.cross_entropy(dir_logits.reshape(-1, 2)[pos_index].float(), dir_targets, reduction="sum") / norm
    else:
        l_box = l_dir = box_preds.sum() * 0.0
    total = config.cls_weight * l_cls + config.box_weight * l_box + config.dir_weight * l_dir
    return LossParts(total=total, cls=float(l_cls.detach()), box=float(l_box.detach()), dir=float(l_dir.detach()),
                     num_pos=num_pos)
