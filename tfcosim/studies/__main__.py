"""``python -m tfcosim.studies compare ...``: :mod:`tfcosim.studies.compare`."""
import argparse
import sys

from .compare import add_arguments, main

if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m tfcosim.studies", allow_abbrev=False)
    sub = ap.add_subparsers(dest="cmd", required=True)
    add_arguments(sub.add_parser("compare", help="run our master and third-party engines, print max differences"))
    sys.exit(main(ap.parse_args()))
