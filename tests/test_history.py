"""Every scene's history in one format: summary.json's "history" rows under "history_columns",
read by name (mpsph.io.summary.history) and plotted (mpsph.app.plot.histories) without knowing
the scene; the summaries kept from before, which carried it under their scene's own key, read
the same way."""
import json

import pytest
from conftest import ROOT

from mpsph.app.plot import histories
from mpsph.io import summary as summary_io
from mpsph.setup.case import load

KEPT = ROOT / "docs" / "validation" / "data"


@pytest.mark.parametrize("path, column", [("droplet/d0_r12.json", "u_star"),
                                          ("benard/box2d_ra1e4.json", "nu_mean")])
def test_a_kept_summary_reads_as_the_one_format(path, column):
    raw = json.loads((KEPT / path).read_text())
    s = summary_io.read(KEPT / path)
    legacy = next(rows for _, rows in summary_io.LEGACY_HISTORIES if rows in raw)
    assert s["history"] == raw[legacy] and column in s["history_columns"]
    values = summary_io.history(s, column)
    assert values == [r[s["history_columns"].index(column)] for r in raw[legacy]] and len(values) > 3
    assert [title for title, _, _ in histories(s)][1:] == s["history_columns"][1:]


def test_a_column_that_is_not_there_names_those_that_are():
    s = {"history_columns": ["t", "amplitude"], "history": [[0.0, 1.0]]}
    assert summary_io.history(s, "amplitude") == [1.0]
    with pytest.raises(KeyError, match="'u_star': the history's columns are"):
        summary_io.history(s, "u_star")


@pytest.mark.parametrize("case", ["cavity2d", "cavity3d", "droplet2d", "tgv2d", "benard2d"])
def test_every_scene_names_its_columns_time_first(case):
    c = load(ROOT / "cases" / f"{case}.toml")
    cols = c.scene.history_columns(c)
    assert cols[0] == "t" and len(set(cols)) == len(cols) > 1
