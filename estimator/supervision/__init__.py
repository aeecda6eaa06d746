"""Sensor supervision: what decides how each sample is used, apart from the filters.

Each module keeps its own state record and sets its own ``status`` bits:

- ``screening``: non-finite, invalid and all-zero samples;
- ``gate``: the chi-square gate with its timeout, shared by both sensors;
- ``accelerometer``: the gravity measurement, its low-pass filter and the
  acceleration-aware noise;
- ``magnetometer``: the field reference, disturbance detection, a lasting new
  field, and the field-error-aware noise;
- ``rest``: rest detection and the zero-rate pseudo-measurement;
- ``recovery``: re-alignment when both sensors have disagreed with the estimate
  for too long.

``estimator.online.Estimator.step`` calls them in that order.
"""
