"""``python -m resetband`` runs the command line."""

from .cli import console

console()
