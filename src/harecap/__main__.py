"""``python -m harecap``: the same command line as ``harecap``."""

from harecap.cli import main

main()
