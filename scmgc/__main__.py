"""``python -m scmgc``: the same command line as ``scmgc``."""

from scmgc.cli import main

main(prog_name="scmgc")
