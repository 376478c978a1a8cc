"""``python -m gearcad``: the command line."""

from gearcad.cli import console

console()
