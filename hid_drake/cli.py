"""The ``hid-drake`` command line (filled in by the experiments)."""

import sys


def main(argv=None) -> int:
    print("hid-drake: no commands yet", file=sys.stderr)
    return 2
