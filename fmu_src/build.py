"""Build ``AttitudeEstimator.fmu``, ``DronePlant.fmu``, ``DroneAttitude.ssp`` and
``AttitudeEstimatorNative.fmu`` (``native_build.py``: the C core with a C FMI wrapper, no
Python) reproducibly.

Each FMU is pythonfmu's build of one slave module, bundled with
``fmu_support.py``, ``ccore/`` (the compiled-core loader) and the library it
wraps (``estimator/`` or ``plant/``), then repacked: entries sorted,
timestamps fixed, ``__pycache__`` dropped, and a ``resources/requirements.txt``
added for ``pythonfmu deploy``. A package with a C core (``<package>/csrc/``)
gets it compiled for each platform of ``ccore.build.FMU_PLATFORMS`` whose gcc
is installed (``x86_64-w64-mingw32-gcc`` for win64); the C sources themselves
are not bundled. With the GUID derived from the bundled files
(``fmu_support``) and a compiler output that depends on the sources only, the
same sources give the same bytes.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

from pythonfmu import FmuBuilder

from ccore import build as cbuild

from . import native_build
from .archive import write_zip
from .ssp import write_ssp

ROOT = Path(__file__).resolve().parent.parent
SOURCE = Path(__file__).resolve().parent
CCORE = ROOT / "ccore"

#: Never bundled: caches, C sources (compiled instead), libraries built for this machine.
_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "csrc", "_*_core_*")

#: FMI capability flags written into ``<CoSimulation>`` (state save/restore works).
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

SSP_NAME = "DroneAttitude.ssp"


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: its slave module, the library package it bundles, its Python needs."""

    model: str
    script: Path
    package: Path
    requirements: tuple[str, ...]

    def sources(self) -> list[Path]:
        """Every file whose change makes the FMU out of date."""
        return [self.script, SOURCE / "fmu_support.py", SOURCE / "build.py",
                SOURCE / "archive.py",
                *sorted(CCORE.glob("*.py")), *sorted(self.package.rglob("*.py")),
                *sorted(self.package.glob("csrc/*.[ch]"))]


FMUS = (
    FmuSpec("AttitudeEstimator", SOURCE / "attitude_estimator.py", ROOT / "estimator",
            ("numpy",)),
    FmuSpec("DronePlant", SOURCE / "drone_plant.py", ROOT / "plant", ("numpy",)),
)


def build(dest: Path | str = ROOT / "dist") -> list[Path]:
    """Build both FMUs, the SSP of the coupled system and the native estimator FMU into
    ``dest``; returns their paths."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    estimator, plant = (build_one(spec, dest) for spec in FMUS)
    return [estimator, plant, write_ssp(estimator, plant, dest / SSP_NAME),
            native_build.build_native(dest)]


def build_one(spec: FmuSpec, dest: Path) -> Path:
    """Build the FMU of ``spec`` into ``dest / <model>.fmu``."""
    with tempfile.TemporaryDirectory(prefix="fmu_build_") as work:
        work = Path(work)
        package = work / spec.package.name
        shutil.copytree(spec.package, package, ignore=_IGNORE)
        if cbuild.sources(spec.package):
            _compile_core(spec, package)
        ccore = work / CCORE.name
        shutil.copytree(CCORE, ccore, ignore=shutil.ignore_patterns("__pycache__", "build.py"))
        raw = FmuBuilder.build_FMU(
            spec.script, dest=work / "raw",
            project_files=[SOURCE / "fmu_support.py", package, ccore], **OPTIONS,
        )
        target = dest / f"{spec.model}.fmu"
        _repack(raw, target, requirements="\n".join(spec.requirements) + "\n")
    return target


def _compile_core(spec: FmuSpec, dest: Path) -> None:
    """The package's C core for every FMU platform with a compiler here, into ``dest``."""
    for tag in cbuild.FMU_PLATFORMS:
        try:
            cbuild.compile_library(spec.package, dest, tag)
        except FileNotFoundError as missing:
            warnings.warn(f"{spec.model}.fmu: {missing}; on {tag} it runs the numpy reference",
                          stacklevel=3)
        except subprocess.CalledProcessError as error:
            raise RuntimeError(f"{spec.model}.fmu: compiling the {tag} core failed:\n"
                               f"{error.stderr}") from None


def _repack(raw: Path, target: Path, requirements: str) -> None:
    """Rewrite ``raw`` into ``target`` with sorted entries and fixed timestamps."""
    with zipfile.ZipFile(raw) as source:
        entries = {info.filename: source.read(info) for info in source.infolist()
                   if "__pycache__" not in info.filename}
    entries["resources/requirements.txt"] = requirements.encode()
    write_zip(target, entries)


def is_stale(dest: Path | str = ROOT / "dist") -> bool:
    """True when an FMU in ``dest`` is missing or older than one of its sources."""
    dest = Path(dest)
    if not (dest / SSP_NAME).exists() or native_build.is_stale(dest):
        return True
    for spec in FMUS:
        fmu = dest / f"{spec.model}.fmu"
        if not fmu.exists():
            return True
        built = fmu.stat().st_mtime
        if any(path.stat().st_mtime > built for path in spec.sources()):
            return True
    return False
