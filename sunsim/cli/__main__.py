"""``python -m sunsim.cli``: the same entry point as the ``sunsim`` console script."""

from sunsim.cli import main

main()
