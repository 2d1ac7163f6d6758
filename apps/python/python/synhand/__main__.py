"""The ``synhand`` command line, from the Python package (``python -m synhand ...`` or the
``synhand`` script the install puts on PATH): the same commands as the Rust binary."""

import sys

from . import _synhand


def main(argv=None):
    argv = sys.argv if argv is None else argv
    return _synhand.cli(["synhand", *argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
