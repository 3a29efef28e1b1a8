"""Command line: ``python -m roadside <command>``; thin faces over the package's functions."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _notebooks(args: argparse.Namespace) -> int:
    from roadside.notebooks import run_notebooks

    run_notebooks(args.profile, args.out, only=args.only)
    return 0


def _pillars_run_dir(profile: str, variant: str):
    from roadside.paths import BUILD_DIR

    return BUILD_DIR / "pillars" / f"{Path(profile).stem}-{variant}"


def _train3d(args: argparse.Namespace) -> int:
    import torch

    from roadside.config import load_profile
    from roadside.paths import dataset_dir
    from roadside.pillars.train import train

    profile = load_profile(args.profile)
    if args.threads:
        torch.set_num_threads(args.threads)
    data = Path(args.data) if args.data else dataset_dir(profile.name)
    run = Path(args.run) if args.run else _pillars_run_dir(args.profile, args.variant)
    result = train(profile, args.variant, data, run, device=args.device, progress=not args.no_progress,
                   stop_after_epochs=args.stop_after_epochs)
    last = result.history[-1] if result.history else {}
    print(f"train3d {args.variant} under {profile.name}: {result.epochs_done}/{result.epochs} epochs, "
          f"{result.train_frames} frames, {result.train_minutes:.1f} min, loss {last.get('loss', float('nan')):.4f}"
          f" -> {result.model_path}")
    return 0


def _predict3d(args: argparse.Namespace) -> int:
    import torch

    from roadside.config import load_profile
    from roadside.pillars.predict import PillarsDetector, predict_split

    if args.threads:
        torch.set_num_threads(args.threads)
    infer = load_profile(args.profile).pillars.infer
    model = Path(args.model)
    detector = PillarsDetector.from_checkpoint(model, infer, device=args.device)
    out = Path(args.out) if args.out else model.parent / f"pred_{args.split}"
    files = predict_split(detector, args.data, args.split, out, progress=not args.no_progress, resume=args.resume)
    print(f"predict3d: {len(files)} prediction files (label_velo form, 16 columns) -> {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m roadside", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    nb = sub.add_parser("notebooks", help="run the numbered notebooks with papermill")
    nb.add_argument("--profile", default="cpu", help="profile name (configs/NAME.yaml) or YAML path")
    nb.add_argument("--out", required=True, help="folder for the executed notebooks")
    nb.add_argument("--only", nargs="*", help="run only notebooks whose names start with these prefixes")
    nb.set_defaults(func=_notebooks)

    from roadside.pillars.config import VARIANTS

    t3 = sub.add_parser("train3d", help="train PointPillars (a variant under a profile's budget), resumable")
    t3.add_argument("--profile", default="cpu", help="profile name (configs/NAME.yaml) or YAML path: the budget")
    t3.add_argument("--variant", default="roadside360", choices=VARIANTS, help="range, pillars and anchors")
    t3.add_argument("--data", help="dataset folder (default: data/<profile>)")
    t3.add_argument("--run", help="run folder (default: build/pillars/<profile>-<variant>); resumed if present")
    t3.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    t3.add_argument("--threads", type=int, default=0, help="torch CPU threads (default: torch's choice)")
    t3.add_argument("--stop-after-epochs", type=int, help="stop once this many epochs are done (resume later)")
    t3.add_argument("--no-progress", action="store_true", help="no progress bar")
    t3.set_defaults(func=_train3d)

    p3 = sub.add_parser("predict3d", help="write PointPillars KITTI prediction files for a split")
    p3.add_argument("--model", required=True, help="model.pt of a train3d run")
    p3.add_argument("--data", required=True, help="dataset folder")
    p3.add_argument("--split", default="test", choices=("train", "val", "test"))
    p3.add_argument("--out", help="output folder (default: <run>/pred_<split>)")
    p3.add_argument("--profile", default="cpu", help="profile whose pillars.infer settings to use")
    p3.add_argument("--device", default="cpu")
    p3.add_argument("--threads", type=int, default=0)
    p3.add_argument("--resume", action="store_true", help="skip frames whose file exists")
    p3.add_argument("--no-progress", action="store_true")
    p3.set_defaults(func=_predict3d)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
