"""benchmarks/results_check.py: docs/results.md § 6 agrees with docs/data, and an edited number is caught."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "results_check.py"


def _check(results: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--results", str(results), "--data", str(ROOT / "docs" / "data")],
                          capture_output=True, text=True, timeout=120)


def test_section_6_agrees_with_its_data():
    res = _check(ROOT / "docs" / "results.md")
    assert res.returncode == 0, res.stdout + res.stderr


def test_a_number_edited_away_from_its_data_fails(tmp_path):
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    for old, new, what in [("| 50 % | 6 / 6 | 25 / **23** |", "| 50 % | 6 / 6 | 25 / **24** |", "trained at 25 %"),
                           ("| pace 2 | 0.10 (0.17) |", "| pace 2 | 0.11 (0.17) |", "'pace'"),
                           ("median 0.10; random baseline 0.32", "median 0.11; random baseline 0.32", "(3)")]:
        assert old in text, old
        edited = tmp_path / "results.md"
        edited.write_text(text.replace(old, new), encoding="utf-8")
        res = _check(edited)
        assert res.returncode == 1 and what in res.stdout, res.stdout
