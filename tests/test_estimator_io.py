"""``cosim.estimator_io``: the estimator outputs become an ``Estimate`` by name, not by position."""

from __future__ import annotations

import numpy as np

from cosim.estimator_io import ESTIMATE, estimate_from
from estimator import STATE_NAMES


def test_estimate_columns_are_picked_by_output_name():
    # Row r, column c holds 100 r + c: every value says where it came from.
    values = 100.0 * np.arange(3)[:, None] + np.arange(len(ESTIMATE))
    estimate = estimate_from(values, np.zeros(3, dtype=np.int64), 1e-4)
    for i, name in enumerate(STATE_NAMES):
        np.testing.assert_array_equal(estimate.x[:, i], values[:, ESTIMATE.index(name)])
        np.testing.assert_array_equal(estimate.std[:, i],
                                      values[:, ESTIMATE.index(f"std_{name}")])
    np.testing.assert_array_equal(estimate.nis, values[:, ESTIMATE.index("nis")])
    assert estimate.step_time == 1e-4
