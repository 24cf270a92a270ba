"""Only what pyproject.toml cannot say: map the top-level grammars/ and specs/ folders to
`scmgc.grammars` and `scmgc.specs` (the bundled specs: `scmgc pipeline`'s default)."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["scmgc", "scmgc.*"]) + ["scmgc.grammars", "scmgc.specs"],
    package_dir={"scmgc.grammars": "grammars", "scmgc.specs": "specs"},
)
