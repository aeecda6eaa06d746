"""The ``status`` bit set reported with every estimate (``INTERFACE.md``).

Bits 1-16 are the interface's own and keep their meaning. Bits from 32 on say
why a sensor was not used, or what else the supervision did; they are
additive: a rejected magnetometer sets ``MAG_REJECTED`` and a cause bit.
"""

from __future__ import annotations

from enum import IntFlag


class Status(IntFlag):
    """What happened during the last step; several bits may be set at once (see ``MEANING``)."""

    ACC_REJECTED = 1
    MAG_REJECTED = 2
    INPUT_NOT_FINITE = 4
    NEAR_SINGULARITY = 8
    REINITIALIZED = 16
    ACC_GATED = 32
    MAG_GATED = 64
    MAG_DISTURBED = 128
    SAMPLE_ZERO = 256
    MAG_NO_REFERENCE = 512
    GATE_TIMEOUT = 1024
    REST = 2048
    MAG_NEW_FIELD = 4096
    ACC_NORM = 8192
    GYRO_SATURATED = 16384


MEANING: dict[Status, str] = {
    Status.ACC_REJECTED: "accelerometer sample valid but not used (a cause bit says why)",
    Status.MAG_REJECTED: "magnetometer sample valid but not used (a cause bit says why)",
    Status.INPUT_NOT_FINITE: "an input sample was not finite (skipped)",
    Status.NEAR_SINGULARITY: "attitude near the Euler singularity (theta near +-90 deg)",
    Status.REINITIALIZED: "filter (re)initialised from the accelerometer and magnetometer",
    Status.ACC_GATED: "accelerometer NIS above acc_gate",
    Status.MAG_GATED: "magnetometer NIS above mag_gate",
    Status.MAG_DISTURBED: "field norm or dip off the reference (magnetic disturbance)",
    Status.SAMPLE_ZERO: "an all-zero accelerometer or magnetometer vector (no sample)",
    Status.MAG_NO_REFERENCE: "no field reference yet, or the field looks vertical",
    Status.GATE_TIMEOUT: "a sensor past gate_timeout used with its noise inflated to the gate",
    Status.REST: "rest detected: zero-rate update of the gyro bias",
    Status.MAG_NEW_FIELD: "a lasting new field accepted as the magnetometer reference",
    Status.ACC_NORM: "specific-force norm off g by more than acc_norm_tolerance",
    Status.GYRO_SATURATED: "gyro sample at its full scale (gyro_range): attitude sigma widened",
}


def describe() -> str:
    """Every bit and its meaning, for the ``status`` variable's description."""
    return "; ".join(f"{int(bit)} {MEANING[bit]}" for bit in Status)
