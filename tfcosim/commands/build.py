"""``tfcosim build``: the four FMUs and the SSP into a folder."""
from __future__ import annotations

from pathlib import Path



def add_arguments(b) -> None:
    b.add_argument("--out", default="build", help="output folder (default: build)")
    b.add_argument("--quiet", action="store_true")


def main(args) -> int:
    from ..build.builder import build_all
    paths = build_all(Path(args.out), quiet=args.quiet)
    if not args.quiet:
        for p in paths:
            print(p)
    return 0
