"""The `heven` command."""

import sys


def main(argv: list[str] | None = None) -> int:
    print("heven: not yet wired", file=sys.stderr)
    return 2
