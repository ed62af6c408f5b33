"""The ``innermouth`` command: the same program as the Rust binary."""

import sys

from . import _innermouth


def main() -> None:
    """Runs the command line with ``sys.argv`` and exits with its code."""
    sys.exit(_innermouth.main(["innermouth", *sys.argv[1:]]))
