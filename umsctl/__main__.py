"""Command-line entry point: ``umsctl SUBCOMMAND ...`` (or ``python -m umsctl``).

Every subcommand takes ``--json`` and then prints exactly one JSON object on stdout. A user
error (bad file, bad value) prints one line ``umsctl: error: ...`` on stderr and exits 2.
"""

from __future__ import annotations

import os
import sys

from umsctl.cli import build_parser
from umsctl.exceptions import UmsctlError


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 user error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except UmsctlError as exc:
        print(f"umsctl: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print("umsctl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
