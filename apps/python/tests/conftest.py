import os
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def synhand_cli():
    """The command line to compare against: the Rust binary CI built (SYNHAND_BIN), else the
    `synhand` script this package installs."""
    beside = Path(sys.executable).parent / "synhand"
    b = os.environ.get("SYNHAND_BIN") or (str(beside) if beside.exists() else shutil.which("synhand"))
    if not b:
        pytest.fail("no synhand command line: set SYNHAND_BIN or install the package")
    return b
