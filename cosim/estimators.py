"""The two estimator FMUs a command can run (``--estimator``); both give the same outputs.

``native``: ``AttitudeEstimatorNative.fmu``, the estimator's C core behind a C
FMI wrapper (no Python in the host); ``python``: ``AttitudeEstimator.fmu``, the
pythonfmu FMU. Both are built into the same folder (``build_fmu.py``).
"""

#: ``--estimator`` name -> file name of that FMU in the FMU folder.
ESTIMATORS = {"native": "AttitudeEstimatorNative.fmu", "python": "AttitudeEstimator.fmu"}
