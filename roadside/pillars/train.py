"""Train PointPillars: resumable, deterministic, checkpointed every epoch, loss curve as CSV.

A run folder holds::

    run.json        the resolved run: variant, budget, anchors, data, frames
    checkpoint.pt   model + optimiser + schedule + history after the last finished epoch (resume point)
    model.pt        the model alone with its variant and anchors (what ``predict`` loads)
    loss.csv        one row per epoch: losses, positives, learning rate, seconds

Every file is written atomically (``roadside.atomic``); a run killed at any point restarts from the
last finished epoch and ends with the same weights as an uninterrupted one. Checkpoints hold only
tensors and plain data and are read with ``torch.load(..., weights_only=True)``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import pickle
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from roadside.atomic import write_text_atomic, write_with
from roadside.config import Profile, to_dict
from roadside.kitti.dataset import KittiDataset
from roadside.pillars.anchors import AnchorSet, anchor_grid, anchor_sizes_from_labels
from roadside.pillars.config import PillarsVariant
from roadside.pillars.data import PillarFrames, collate, subsample_frames, training_boxes
from roadside.pillars.loss import pointpillars_loss
from roadside.pillars.model import PointPillars

FORMAT = "roadside.pillars/1"
LOSS_COLUMNS = ("epoch", "steps", "frames", "loss", "cls_loss", "box_loss", "dir_loss", "positives_per_frame",
                "lr", "seconds")


@dataclass(frozen=True)
class TrainResult:
    """What a finished (or stopped) training call leaves: paths and the loss history (one dict per epoch)."""

    run_dir: Path
    model_path: Path
    epochs_done: int
    epochs: int
    train_frames: int
    train_minutes: float
    history: list[dict]


def build_model(variant: PillarsVariant, anchors: AnchorSet, seed: int) -> PointPillars:
    """A freshly initialised network, its weights drawn from ``seed`` (the global generator is left as it was)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return PointPillars(variant, anchors.num_per_cell)


def save_torch(path: Path, obj: dict) -> None:
    """``torch.save`` through an atomic write."""
    write_with(path, lambda tmp: torch.save(obj, tmp))


def load_torch(path: str | Path, device: str | torch.device = "cpu") -> dict:
    """``torch.load`` with ``weights_only=True`` (tensors and plain data only)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    try:
        obj = torch.load(path, map_location=device, weights_only=True)
    except (RuntimeError, EOFError, pickle.UnpicklingError) as err:
        raise ValueError(f"{path}: not a readable checkpoint ({type(err).__name__}: {str(err)[:200]})") from None
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} checkpoint")
    return obj


def _loss_csv(history: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=LOSS_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in history:
        writer.writerow({k: (f"{row[k]:.6g}" if isinstance(row[k], float) else row[k]) for k in LOSS_COLUMNS})
    return buf.getvalue()


def train(
    profile: Profile,
    variant_name: str,
    data_root: str | Path,
    run_dir: str | Path,
    device: str = "cpu",
    progress: bool = True,
    stop_after_epochs: int | None = None,
) -> TrainResult:
    """Train variant ``variant_name`` of ``profile.pillars`` under its budget ``profile.pillars.train``.

    Args:
        profile: gives the variant, the budget (epochs, frames, batch, lr, augmentation) and the seed.
        variant_name: ``"paper"`` or ``"roadside360"``.
        data_root: a dataset folder (``KittiDataset`` layout); trains on its ``train`` split.
        run_dir: the run folder (created; resumed from if it holds a checkpoint of the same run).
        device: ``"cpu"`` or e.g. ``"cuda"``.
        progress: show a tqdm bar per epoch.
        stop_after_epochs: return once this many epochs are done in total (the run stays resumable);
            None trains to the budget's last epoch.

    Raises:
        ValueError: ``run_dir`` holds a checkpoint of a different run (variant, budget, anchors or frames).
    """
    cfg = profile.pillars
    variant, budget = cfg.variant(variant_name), cfg.train
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    dataset = KittiDataset(data_root)
    frame_ids = subsample_frames(dataset.frame_ids("train"), budget.max_train_frames)
    if not frame_ids:
        raise ValueError(f"{data_root}: the train split is empty")
    boxes, types = training_boxes(dataset, frame_ids, budget.min_points_per_box)
    anchors = anchor_sizes_from_labels(boxes, types, variant.anchors)
    # what decides the weights (the worker count does not: samples are seeded by (seed, epoch, index))
    budget_dict = {k: v for k, v in to_dict(budget).items() if k != "num_workers"}
    signature = {"variant_name": variant_name, "variant": to_dict(variant), "train": budget_dict,
                 "anchors": anchors.to_dict(),
                 "frames_sha256": hashlib.sha256("\n".join(frame_ids).encode()).hexdigest()}
    dev = torch.device(device)
    model = build_model(variant, anchors, budget.seed).to(dev)
    if dev.type == "cpu":
        model = model.to(memory_format=torch.channels_last)
    optimizer = torch.optim.AdamW(model.parameters(), lr=budget.lr, weight_decay=budget.weight_decay)
    steps_per_epoch = math.ceil(len(frame_ids) / budget.batch_size)
    scheduler = torch.optim.lr_scheduler.OneCycleLR(
        optimizer, max_lr=budget.lr, total_steps=budget.epochs * steps_per_epoch, pct_start=budget.pct_start,
        div_factor=budget.div_factor, base_momentum=0.85, max_momentum=0.95)
    ckpt_path, model_path = run_dir / "checkpoint.pt", run_dir / "model.pt"
    history: list[dict] = []
    start_epoch, elapsed = 0, 0.0
    if ckpt_path.is_file():
        ckpt = load_torch(ckpt_path, dev)
        if ckpt["signature"] != signature:
            raise ValueError(f"{run_dir}: holds a checkpoint of a different run (variant, budget, anchors or "
                             "training frames differ); use another run folder or delete it")
        model.load_state_dict(ckpt["model"])
        optimizer.load_state_dict(ckpt["optimizer"])
        scheduler.load_state_dict(ckpt["scheduler"])
        start_epoch, elapsed, history = int(ckpt["epoch"]), float(ckpt["elapsed_s"]), list(ckpt["history"])
    write_text_atomic(run_dir / "run.json", json.dumps(
        {**signature, "profile": profile.name, "data_root": str(data_root), "train_frames": len(frame_ids),
         "steps_per_epoch": steps_per_epoch, "device": device}, indent=1) + "\n")

    grid = anchor_grid(anchors, variant)
    frames = PillarFrames(data_root, frame_ids, variant, grid, budget.augment, budget.seed, budget.min_points_per_box)
    last_epoch = budget.epochs if stop_after_epochs is None else min(budget.epochs, stop_after_epochs)
    for epoch in range(start_epoch, last_epoch):
        t0 = time.perf_counter()
        order = np.random.default_rng((budget.seed, epoch)).permutation(len(frame_ids))
        batches = [[(int(i), epoch) for i in order[s:s + budget.batch_size]]
                   for s in range(0, len(order), budget.batch_size)]
        loader = torch.utils.data.DataLoader(frames, batch_sampler=batches, collate_fn=collate,
                                             num_workers=budget.num_workers)
        model.train()
        sums = {"loss": 0.0, "cls_loss": 0.0, "box_loss": 0.0, "dir_loss": 0.0, "pos": 0}
        bar = tqdm(loader, total=len(batches), desc=f"train3d {variant_name} epoch {epoch + 1}/{budget.epochs}",
                   disable=not progress, leave=False)
        for batch in bar:
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=budget.bf16):
                cls, box, direction = model(batch["points"].to(dev), batch["num_points"].to(dev),
                                            batch["coords"].to(dev), batch["batch_size"])
            parts = pointpillars_loss(cls, box, direction, batch["labels"].to(dev), batch["pos_index"].to(dev),
                                      batch["box_targets"].to(dev), batch["dir_targets"].to(dev), budget.loss)
            optimizer.zero_grad(set_to_none=True)
            parts.total.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), budget.grad_clip_norm)
            optimizer.step()
            scheduler.step()
            n = batch["batch_size"]
            sums["loss"] += float(parts.total.detach()) * n
            sums["cls_loss"] += parts.cls * n
            sums["box_loss"] += parts.box * n
            sums["dir_loss"] += parts.dir * n
            sums["pos"] += parts.num_pos
            bar.set_postfix(loss=f"{float(parts.total.detach()):.3f}")
        seconds = time.perf_counter() - t0
        elapsed += seconds
        nf = len(frame_ids)
        history.append({"epoch": epoch + 1, "steps": len(batches), "frames": nf, "loss": sums["loss"] / nf,
                        "cls_loss": sums["cls_loss"] / nf, "box_loss": sums["box_loss"] / nf,
                        "dir_loss": sums["dir_loss"] / nf, "positives_per_frame": sums["pos"] / nf,
                        "lr": float(scheduler.get_last_lr()[0]), "seconds": seconds})
        state = {k: v.contiguous() for k, v in model.state_dict().items()}
        save_torch(model_path, {"format": FORMAT, "variant_name": variant_name, "variant": to_dict(variant),
                                "anchors": anchors.to_dict(), "model": state, "epochs": epoch + 1,
                                "train_frames": nf, "train_minutes": elapsed / 60, "profile": profile.name})
        save_torch(ckpt_path, {"format": FORMAT, "signature": signature, "epoch": epoch + 1, "elapsed_s": elapsed,
                               "history": history, "model": state, "optimizer": optimizer.state_dict(),
                               "scheduler": scheduler.state_dict()})
        write_text_atomic(run_dir / "loss.csv", _loss_csv(history))
    return TrainResult(run_dir=run_dir, model_path=model_path, epochs_done=len(history), epochs=budget.epochs,
                       train_frames=len(frame_ids), train_minutes=elapsed / 60, history=history)
