"""Build ``AttitudeEstimatorNative.fmu``: the estimator's C core behind a C FMI 2.0 wrapper.

The FMU holds

- ``modelDescription.xml`` from ``model_description.model_description`` (the
  variable table of ``estimator/variables.py``, with ``<SourceFiles>``);
- ``binaries/linux64/AttitudeEstimatorNative.so`` (gcc) and
  ``binaries/win64/AttitudeEstimatorNative.dll`` (``x86_64-w64-mingw32-gcc``),
  each when its compiler is installed (a missing one is warned about);
- ``sources/``: the core (``estimator/csrc/*.[ch]``), the wrapper
  (``fmu_src/native/fmi2_estimator.c``), the generated ``ae_variables.h``
  (``c_header.header()``) and ``ae_guid.h``, the FMI 2.0 headers of the
  installed fmpy (taken at build time, not kept in this repository) and a
  ``buildDescription.xml``, so ``fmpy``'s ``build_platform_binary`` (or any tool
  reading FMI 2.0 ``<SourceFiles>``) rebuilds the binary on another platform.

The GUID is a hash of the sources and the model description, and the
compilers' output depends on the sources only, so the same sources give the
same bytes (entries sorted, fixed timestamps: ``archive.write_zip``).
"""

from __future__ import annotations

import hashlib
import subprocess
import tempfile
import uuid
import warnings
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from ccore import build as cbuild
from ccore import library_suffix

from .archive import write_zip
from .c_header import header
from .model_description import model_description

ROOT = Path(__file__).resolve().parent.parent
SOURCE = Path(__file__).resolve().parent
NATIVE = SOURCE / "native"
CORE = ROOT / "estimator" / "csrc"

MODEL = "AttitudeEstimatorNative"
DESCRIPTION = (
    "Attitude (Euler angles 1-2-3) and gyro-bias estimation from gyro, accelerometer and "
    "magnetometer by a continuous-discrete EKF, UKF or EnKF (native C, no Python)"
)
ATTRIBUTES = {"author": "drone-attitude-fmu contributors", "version": "0.2.0",
              "license": "MIT"}
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 60.0, "stepSize": 0.01}
LOG_CATEGORIES = ("logStatusError", "logStatusWarning", "logAll")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"

#: Extra compiler flags per platform: on Linux only the fmi2 functions are exported.
_EXTRA = {"linux64": ("-fvisibility=hidden",), "win64": ()}


def fmi_headers_folder() -> Path:
    """The FMI headers of the installed fmpy (``<fmpy>/c-code``)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def sources() -> list[Path]:
    """Every file of this repository whose change makes the native FMU out of date."""
    return [*sorted(CORE.glob("*.[ch]")), *sorted(NATIVE.glob("*.[ch]")),
            SOURCE / "native_build.py", SOURCE / "c_header.py", SOURCE / "model_description.py",
            SOURCE / "archive.py", SOURCE / "fmu_support.py", ROOT / "estimator" / "variables.py",
            ROOT / "estimator" / "status.py", ROOT / "ccore" / "build.py"]


def _c_sources() -> dict[str, bytes]:
    """The C files for ``sources/`` (flat), without the GUID header."""
    files = {path.name: path.read_bytes() for path in sorted(CORE.glob("*.[ch]"))}
    files.update((path.name, path.read_bytes()) for path in sorted(NATIVE.glob("*.[ch]")))
    files["ae_variables.h"] = header().encode()
    folder = fmi_headers_folder()
    files.update((name, (folder / name).read_bytes()) for name in FMI_HEADERS)
    return files


def _compiled(files: dict[str, bytes]) -> list[str]:
    return sorted(name for name in files if name.endswith(".c"))


def _description(guid: str, c_files: list[str]) -> bytes:
    return model_description(MODEL, guid, DESCRIPTION, source_files=c_files,
                             log_categories=LOG_CATEGORIES,
                             default_experiment=DEFAULT_EXPERIMENT, attributes=ATTRIBUTES)


def build_description(c_files: list[str]) -> bytes:
    """``sources/buildDescription.xml`` (the fmiBuildDescription schema of FMI 3.0)."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = SubElement(root, "BuildConfiguration", modelIdentifier=MODEL)
    file_set = SubElement(configuration, "SourceFileSet", language="C99")
    for name in c_files:
        SubElement(file_set, "SourceFile", name=name)
    SubElement(configuration, "Library", name="m", description="libm (not on Windows)")
    indent(root)
    return tostring(root, encoding="UTF-8", xml_declaration=True)


def guid_of(files: dict[str, bytes], description: bytes) -> str:
    """The GUID: a hash of the sources and of the model description without its GUID."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    digest.update(description)
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"


def build_native(dest: Path | str = ROOT / "dist") -> Path:
    """Build ``dest / AttitudeEstimatorNative.fmu`` and return its path."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    files = _c_sources()
    c_files = _compiled(files)
    guid = guid_of(files, _description(_GUID_PLACEHOLDER, c_files))
    files["ae_guid.h"] = (f"/* Generated by fmu_src/native_build.py: do not edit. */\n"
                          f'#define AE_GUID "{guid}"\n').encode()
    files["buildDescription.xml"] = build_description(c_files)
    entries = {f"sources/{name}": content for name, content in files.items()}
    entries["modelDescription.xml"] = _description(guid, c_files)
    with tempfile.TemporaryDirectory(prefix="native_fmu_") as work:
        work = Path(work)
        for name, content in files.items():
            (work / name).write_bytes(content)
        for tag in cbuild.FMU_PLATFORMS:
            output = work / f"{MODEL}{library_suffix(tag)}"
            try:
                cbuild.compile_files(work, c_files, output, tag, _EXTRA[tag])
            except FileNotFoundError as missing:
                warnings.warn(f"{MODEL}.fmu: {missing}; no {tag} binary", stacklevel=2)
                continue
            except subprocess.CalledProcessError as error:
                raise RuntimeError(f"{MODEL}.fmu: compiling for {tag} failed:\n"
                                   f"{error.stderr}") from None
            entries[f"binaries/{tag}/{output.name}"] = output.read_bytes()
    return write_zip(dest / f"{MODEL}.fmu", entries)


def is_stale(dest: Path | str = ROOT / "dist") -> bool:
    """True when the native FMU in ``dest`` is missing or older than one of its sources."""
    fmu = Path(dest) / f"{MODEL}.fmu"
    if not fmu.exists():
        return True
    built = fmu.stat().st_mtime
    return any(path.stat().st_mtime > built for path in sources())
