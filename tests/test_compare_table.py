"""``compare.md``'s table (``cosim.compare.write_outputs``) is a well-formed markdown table.

The rows are made up (no filter runs): what is checked is the writing, a header row
with the column names, then the separator, then one data row per (data set, method),
all with the same number of cells.
"""

from __future__ import annotations

import numpy as np

from cosim import compare


def _cells(line: str) -> list[str]:
    assert line.startswith("|") and line.endswith("|"), line
    return [cell.strip() for cell in line[1:-1].split("|")]


def test_markdown_table_has_a_header_row_as_wide_as_separator_and_data(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for dataset, seeds in (("scenario 1", (0, 1)), ("18_trial.hdf5", (0,))):
        for seed in seeds:
            for method in compare.METHODS:
                metrics = {metric: float(rng.uniform(0.1, 5.0)) for metric in compare.METRICS}
                if dataset.endswith(".hdf5"):  # BROAD: no Euler split, no bias, no NEES
                    metrics.update(roll=np.nan, pitch=np.nan, yaw=np.nan, bias=np.nan,
                                   nees=np.nan)
                rows.append({"dataset": dataset, "seed": seed, "method": method, **metrics})
    table = compare.summarise(rows)
    compare.write_outputs(table, rows, tmp_path, "python -m benchmarks.compare --test")

    lines = (tmp_path / "compare.md").read_text().splitlines()
    table_lines = [line for line in lines if line.startswith("|")]
    header, separator, *data = table_lines
    assert lines[lines.index(header) - 1] == "", "a table needs a blank line before it"
    assert set(_cells(separator)) == {"---"}
    assert _cells(header) == [title for _, title, _ in compare.COLUMNS]
    assert len(_cells(header)) == len(_cells(separator))
    assert len(data) == len(table) == 2 * len(compare.METHODS)
    for line in data:
        assert len(_cells(line)) == len(_cells(separator)), line
    assert _cells(data[0])[:3] == ["scenario 1", compare.METHODS[0], "2"]
