"""The ``status`` bit set reported with every estimate (``INTERFACE.md``)."""

from __future__ import annotations

from enum import IntFlag


class Status(IntFlag):
    """What happened during the last step; several bits may be set at once."""

    ACC_REJECTED = 1
    """The accelerometer sample was valid but not used (gated out or unusable, e.g. all zero)."""
    MAG_REJECTED = 2
    """The magnetometer sample was valid but not used (gated out, unusable, no field reference)."""
    INPUT_NOT_FINITE = 4
    """An input sample had a NaN or inf component; it was skipped."""
    NEAR_SINGULARITY = 8
    """The attitude is near the Euler singularity (theta close to +-90 deg)."""
    REINITIALIZED = 16
    """The estimate was (re)initialised from the accelerometer and magnetometer."""
