"""The estimator FMU runs in a host that is not Python: a C program built with gcc.

The program (``c_host/host.c``) loads libpython with ``RTLD_GLOBAL`` and the
FMU's shared library with ``dlopen``, then drives instantiate, setupExperiment,
initialization, doStep, getReal/getInteger, terminate and freeInstance. The
environment it gets is what the README tells users of Modelica and
Simulink-style tools to provide: ``PYTHONHOME`` (the base installation) and
``PYTHONPATH`` (the site-packages holding numpy).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

HOST = Path(__file__).parent / "c_host" / "host.c"


def _libpython() -> Path | None:
    name = sysconfig.get_config_var("LDLIBRARY") or ""
    candidate = Path(sysconfig.get_config_var("LIBDIR") or "") / name
    return candidate if name.endswith(".so") and candidate.exists() else None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the C host test is Linux only")
@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler (gcc) on this machine")
@pytest.mark.skipif(_libpython() is None,
                    reason="this Python has no shared libpython (built without --enable-shared)")
def test_estimator_fmu_runs_in_a_c_host(fmus, tmp_path):
    executable = tmp_path / "host"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-o", str(executable), str(HOST),
                    "-ldl", "-lm"], check=True)
    unzipped = tmp_path / "fmu"
    zipfile.ZipFile(fmus["AttitudeEstimator"]).extractall(unzipped)
    description = read_model_description(str(fmus["AttitudeEstimator"]))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    names = [f"{s}_{a}" for s in ("gyro", "acc", "mag") for a in "xyz"] + ["psi", "status"]
    env = {
        "PATH": os.environ.get("PATH", ""),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": os.pathsep.join(dict.fromkeys(
            [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])),
        "FMU_GUID": description.guid,
        "FMU_REFS": " ".join(str(vr[n]) for n in names),
    }
    steps = 500
    result = subprocess.run(
        [str(executable), str(_libpython()), str(unzipped.resolve()), "AttitudeEstimator",
         str(steps)], env=env, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    fields = dict(item.split("=") for item in result.stdout.split())
    # A constant yaw rate of 0.1 rad/s for 5 s from a north-facing start: psi = 0.5 rad.
    assert abs(float(fields["psi"]) - 0.1 * steps * 0.01) < 1e-3
    assert int(fields["status"]) == 0
