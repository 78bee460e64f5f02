"""``python -m benchmarks`` = ``tfcosim bench`` (see :mod:`benchmarks.run`)."""
import argparse
import sys

from .run import add_arguments, main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m benchmarks",
                                     description="tfcosim engines side by side (docs/performance.md)")
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))
