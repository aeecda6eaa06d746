"""The chi-square gate on a sensor's NIS, with a timeout so it cannot lock the sensor out.

A chi-square gate alone can reject a sensor for ever once the estimate is
wrong by more than the gate. So after ``timeout`` seconds of uninterrupted
rejections the samples are used again with their noise inflated by
``NIS / gate`` (a correction of bounded size, which shrinks as the
innovation grows), until one passes the gate by itself. ``timeout = 0``
makes the gate soft: always inflate, never reject.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..status import Status


@dataclass
class GateState:
    """How long the sensor has been rejected without a break (s)."""

    rejected_time: float = 0.0


@dataclass(frozen=True)
class Decision:
    """Whether to use the sample, the factor on its noise, and the status bits."""

    use: bool
    inflation: float
    status: Status


def chi_square_gate(state: GateState, nis: float, threshold: float, timeout: float, dt: float,
                    gated: Status) -> Decision:
    """Test ``nis`` against ``threshold`` (0 disables); ``gated`` is the sensor's cause bit."""
    if threshold <= 0 or nis <= threshold:
        state.rejected_time = 0.0
        return Decision(True, 1.0, Status(0))
    if state.rejected_time >= timeout:
        return Decision(True, nis / threshold, Status.GATE_TIMEOUT)
    state.rejected_time += dt
    return Decision(False, 1.0, gated)
