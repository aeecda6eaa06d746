"""Shared fixtures: the FMUs built once per session, and process isolation.

pythonfmu's shared library may crash while the host process finalises the
embedded interpreter (exit code 134), and a Python exception inside an FMU
can leave the instance half freed. Tests therefore drive FMUs in a spawned
child process (``isolated``) and only compare the plain data it returns.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from fmu_src.build import build


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"AttitudeEstimator": path, "DronePlant": path}`` built from this checkout."""
    paths = build(tmp_path_factory.mktemp("dist"))
    return {path.stem: path for path in paths}


def run_isolated(function, *args, **kwargs):
    """Call ``function(*args, **kwargs)`` in a fresh spawned process and return its result."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        return pool.submit(function, *args, **kwargs).result(timeout=600)


@pytest.fixture
def isolated():
    """``isolated(function, *args)`` runs ``function`` in a child process."""
    return run_isolated
