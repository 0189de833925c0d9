"""The ``chitah`` console command."""

import subprocess
import sys

from chitah import __version__
from chitah.cli import main


def test_version_and_help(capsys):
    assert main([]) == 2
    assert "usage: chitah" in capsys.readouterr().err
    out = subprocess.run([sys.executable, "-m", "chitah.cli", "--version"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == f"chitah {__version__}"
