"""``python -m ctkit``: the command line."""

import sys

from ctkit.cli import main

sys.exit(main())
