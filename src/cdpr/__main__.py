"""``python -m cdpr``: the command line."""

from .cli import main

main()
