"""Builds the packages' C cores at install time (``ccore.build``); the rest is in pyproject.toml.

Each core is an optional extension: without a working C compiler the install
still succeeds and the package runs its numpy reference.
"""

import sys
from pathlib import Path

from setuptools import setup

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))  # ccore, from this source tree (a build runs in isolation)

from ccore.build import BuildCores, extensions  # noqa: E402

setup(ext_modules=extensions(ROOT), cmdclass={"build_ext": BuildCores})
