"""Input screening: which samples can reach the filter at all."""

from __future__ import annotations

import numpy as np

from ..status import Status


def usable(sample: np.ndarray, valid: bool, rejected: Status) -> tuple[bool, Status]:
    """Whether a vector sample can be used, and the status bits that say why not.

    An invalid sample (``valid`` false) is skipped silently; a non-finite one
    sets ``INPUT_NOT_FINITE``; an all-zero vector (a common "no sample" code)
    sets ``rejected`` and ``SAMPLE_ZERO``.
    """
    if not valid:
        return False, Status(0)
    if not np.all(np.isfinite(sample)):
        return False, Status.INPUT_NOT_FINITE
    if not np.any(sample):
        return False, rejected | Status.SAMPLE_ZERO
    return True, Status(0)
