"""``python -m gearcad``: the command line."""

import sys

from gearcad.cli import main

sys.exit(main())
