"""Smoke test of the harvest-gap study on a small front (the real run: 20 subproblems)."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd

from regenopt.studies import harvest_gap


def test_harvest_gap_small(tmp_path, capsys):
    doc = tmp_path / "lmi.md"
    doc.write_text("# page\n\n## Other\n\nkept\n")
    assert harvest_gap.main(["--points", "4", "--out", str(tmp_path), "--update",
                             str(doc)]) == 0
    table = pd.read_csv(tmp_path / "harvest_gap.csv")
    assert list(table.columns) == list(harvest_gap.GAP_COLUMNS)
    assert len(table) >= 2 and (table["bound_status"] == "optimal").all()
    # the bound of the same hardware is never below the passive load it contains
    assert (table["gap_W"] >= -1e-6 * 123.4).all()
    assert (table["bound_power_electrical_W"] <= 123.41).all()  # below k1 q/2
    side = json.loads((tmp_path / "harvest_gap.json").read_text())
    assert side["provenance"]["karnopp_power_W"] > 123.0
    assert (tmp_path / "harvest_gap.png").stat().st_size > 10_000
    text = doc.read_text()
    assert "## Other\n\nkept" in text and "## The harvesting gap" in text
    assert text.count("| ") > 10
    assert "| R_e [Ω] |" in capsys.readouterr().out


def test_thin_entry_point_help():
    proc = subprocess.run([sys.executable, "-m", "studies.harvest_gap", "--help"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and "zuo2013-regen" in proc.stdout
