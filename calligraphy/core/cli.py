"""What the ``python -m calligraphy.*`` tools share: bad input ends as one line, not a traceback."""

from __future__ import annotations

import functools
import sys

from calligraphy.core.run_files import RunFolderError


def one_line_errors(main):
    """Wrap a CLI ``main(argv)``: a bad input (ValueError, a missing file, an unusable run folder) prints
    ``error: ...`` on stderr and returns exit status 1; argparse's usage errors keep their status 2."""

    @functools.wraps(main)
    def wrapped(argv=None) -> int:
        try:
            return main(argv) or 0
        except (ValueError, FileNotFoundError, NotADirectoryError, RunFolderError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1

    return wrapped
