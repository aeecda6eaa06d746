"""Property-based tests of the estimator FMU: any input sequence, any step sizes.

Hypothesis draws sequences of samples mixing plausible values, zeros, huge
values, NaN and inf, random validity flags and step sizes from 0.1 ms to 1 s.
Whatever the input: no FMI call fails (so no exception escapes, logged or
not), no output is ever non-finite, and ``status`` says what happened to the
inputs. One spawned child process hosts the FMU for all examples.
"""

from __future__ import annotations

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import fmu_checks
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

NOT_FINITE, ACC_REJECTED, MAG_REJECTED = 4, 1, 2

component = st.one_of(
    st.floats(-60.0, 60.0, allow_nan=False),
    st.sampled_from([0.0, math.nan, math.inf, -math.inf, 1e12]),
)
vector = st.one_of(st.lists(component, min_size=3, max_size=3),
                   st.just([0.0, 0.0, 0.0]))
step = st.tuples(
    st.one_of(st.floats(1e-4, 1.0), st.sampled_from([1e-4, 0.01, 1.0])),
    st.tuples(vector, vector, vector).map(lambda v: [c for part in v for c in part]),
    st.booleans(),
    st.booleans(),
)


@pytest.fixture(scope="module")
def child():
    with ProcessPoolExecutor(max_workers=1,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool


def _expected_not_finite(u, acc_valid, mag_valid) -> bool:
    finite = np.isfinite(np.asarray(u, float))
    return (not finite[:3].all()) or (acc_valid and not finite[3:6].all()) or \
        (mag_valid and not finite[6:].all())


@pytest.mark.parametrize("filter_number", [1, 2, 3])
@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(steps=st.lists(step, min_size=1, max_size=30))
def test_any_input_keeps_the_outputs_finite_and_flagged(fmus, child, filter_number, steps):
    result = child.submit(fmu_checks.estimator_sequence, fmus["AttitudeEstimator"],
                          {"filter": filter_number, "ensemble_size": 20}, steps).result()
    assert result["error"] == ""
    rows = result["rows"]
    assert np.all(np.isfinite(rows))
    for (_, u, acc_valid, mag_valid), row in zip(steps, rows, strict=True):
        status = int(row[-1])
        assert bool(status & NOT_FINITE) == _expected_not_finite(u, acc_valid, mag_valid)
        if acc_valid and np.all(np.asarray(u[3:6]) == 0):
            assert status & ACC_REJECTED
        if mag_valid and np.all(np.asarray(u[6:]) == 0):
            assert status & MAG_REJECTED
        assert np.all(row[6:12] > 0)  # one-sigma values stay positive
