"""The full candidate table on request (biped_ocp.sizing.io.write_candidates_table): Parquet holds
every row and column exactly (float64, names as dictionary-encoded strings, units as metadata);
the report writes only the feasible candidates unless asked."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from biped_ocp.catalog import load_catalog
from biped_ocp.report.sizing_report import write_sizing_report
from biped_ocp.sizing import CHECKS, JointDemand, screen, summarize_units, unit_signals
from biped_ocp.sizing.io import write_candidates_table

T = 0.32
N = 400
TIME = np.arange(N) * T / N
W = 2 * math.pi / T


@pytest.fixture(scope="module")
def result():
    catalog = load_catalog().subset(["310007", "148877"])
    demands = [JointDemand(name, TIME, -0.5 + 0.2 * np.sin(W * TIME + k), 1 + 3 * np.sin(W * TIME + 0.5 + k), 260.0,
                           0.05, period_s=T) for k, name in enumerate(("hip", "knee"))]
    return screen(demands, catalog, [1.0, 3.0, 6.0]), demands, catalog


def test_parquet_holds_every_row_exactly(result, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    res = result[0]
    path = write_candidates_table(res, tmp_path / "all")
    assert path.name == "all.parquet"
    table = pq.read_table(path)
    assert table.num_rows == len(res)
    np.testing.assert_array_equal(table.column("margin").to_numpy(), res.table["margin"])  # bit for bit
    assert table.schema.field("peak_voltage").metadata[b"unit"] == b"V"
    joints = table.column("joint").to_pylist()
    assert joints == [res.joints[j] for j in res.table["joint"]]
    binding = table.column("binding").to_pylist()
    assert binding == [res.binding_name(i) for i in range(len(res))]
    assert {f"util_{c}" for c in CHECKS} <= set(table.column_names)


def test_report_writes_feasible_only_unless_asked(result, tmp_path: Path) -> None:
    res, demands, catalog = result
    units = summarize_units(res)
    shortlist = [unit_signals(u, demands, catalog) for u in units[:1]]
    report = write_sizing_report(res, tmp_path / "r", units, shortlist)
    lines = report.candidates_csv.read_text().splitlines()
    assert 0 < res.n_feasible < len(res), "the demand must make some but not all candidates feasible"
    assert len(lines) - 1 == res.n_feasible and report.all_candidates is None
    full = write_sizing_report(res, tmp_path / "f", units, shortlist, all_candidates=True)
    assert full.all_candidates is not None and full.all_candidates.exists()
    assert full.all_candidates.name in (full.html.read_text())


@pytest.mark.parametrize("objective", ["mass", "energy", "margin"])
def test_ranked_head_is_the_start_of_ranked(result, objective: str) -> None:
    res = result[0]
    for joint in res.joints:
        full = res.ranked(objective, joint)
        n_feasible = int(res.table["feasible"][res.rows(joint)].sum())
        for n in (0, 1, 5, 40, len(full) + 3):
            head = res.ranked_head(objective, joint, n)
            k = min(max(n, n_feasible), len(full))
            np.testing.assert_array_equal(head, full[:k], err_msg=f"{objective} {joint} n={n}")
