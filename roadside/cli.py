"""Command line: ``python -m roadside <command>``; thin faces over the package's functions."""

from __future__ import annotations

import argparse
import sys


def _notebooks(args: argparse.Namespace) -> int:
    from roadside.notebooks import run_notebooks

    run_notebooks(args.profile, args.out, only=args.only)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m roadside", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    nb = sub.add_parser("notebooks", help="run the numbered notebooks with papermill")
    nb.add_argument("--profile", default="cpu", help="profile name (configs/NAME.yaml) or YAML path")
    nb.add_argument("--out", required=True, help="folder for the executed notebooks")
    nb.add_argument("--only", nargs="*", help="run only notebooks whose names start with these prefixes")
    nb.set_defaults(func=_notebooks)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
