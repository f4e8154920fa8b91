"""The `isotrace` command that the wheel installs: the same command-line interface as the Rust
binary (`isotrace mesh`, `render`, `check-mesh`, ...), run by the compiled core."""

import sys
from typing import List, Optional

from ._isotrace import run_cli


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the command line `argv` (default: `sys.argv`, the program's name first) and returns
    its exit status: 0 on success, 1 when the command failed, 2 for a bad command line."""
    args = list(sys.argv if argv is None else argv)
    # the name the usage lines show, whatever path the console script was started by
    args[:1] = ["isotrace"]
    # what Python buffered must come out before the Rust side writes to the same descriptors
    sys.stdout.flush()
    sys.stderr.flush()
    return run_cli(args)


if __name__ == "__main__":
    sys.exit(main())
