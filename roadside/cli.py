"""Command line: ``python -m roadside <command>``; thin faces over the package's functions."""

from __future__ import annotations

import argparse
import os
import sys


def _notebooks(args: argparse.Namespace) -> int:
    from roadside.notebooks import run_notebooks

    run_notebooks(args.profile, args.out, results_dir=args.results, only=args.only)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from roadside.config import load_profile
    from roadside.kitti.export import simulate

    manifest = simulate(load_profile(args.profile), args.out, frames=args.frames, seed=args.seed, workers=args.workers)
    print(f"wrote {manifest}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m roadside", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="simulate the intersection and write a KITTI dataset")
    sim.add_argument("--out", required=True, help="dataset folder (created; resumes a run it started)")
    sim.add_argument("--frames", type=int, required=True, help="frames in all, spread over the profile's scenarios")
    sim.add_argument("--seed", type=int, default=0, help="dataset seed (same seed, same bytes)")
    sim.add_argument("--profile", default="cpu", help="profile name (configs/NAME.yaml) or YAML path")
    sim.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                     help="scenario processes side by side")
    sim.set_defaults(func=_simulate)

    nb = sub.add_parser("notebooks", help="run the numbered notebooks with papermill")
    nb.add_argument("--profile", default="cpu", help="profile name (configs/NAME.yaml) or YAML path")
    nb.add_argument("--out", required=True, help="folder for the executed notebooks")
    nb.add_argument("--results", default="", help="folder for tables/figures/metrics (default build/results-PROFILE)")
    nb.add_argument("--only", nargs="*", help="run only notebooks whose names start with these prefixes")
    nb.set_defaults(func=_notebooks)
    return parser


def main(argv: list[str] | None = None) -> int:
    from roadside.config import ConfigError
    from roadside.kitti.errors import KittiFormatError
    from roadside.kitti.export import ExportError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, ExportError, KittiFormatError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
