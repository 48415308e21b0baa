"""The committed reference report's tables are exactly what regen-report makes of results/reference/."""

import filecmp
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_committed_tables_regenerate_byte_for_byte(tmp_path):
    committed = ROOT / "report" / "tables"
    reference = ROOT / "results" / "reference"
    assert any(reference.glob("*/*/status.json")), f"{reference}: the committed reference records are missing"
    assert committed.is_dir(), f"{committed}: the committed reference report is missing"
    proc = subprocess.run([sys.executable, "-m", "regen_bench.reporting.cli", str(reference),
                           "--out", str(tmp_path), "--tables-only"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    fresh = sorted(p.name for p in (tmp_path / "tables").iterdir())
    assert fresh == sorted(p.name for p in committed.iterdir())
    for name in fresh:
        assert filecmp.cmp(tmp_path / "tables" / name, committed / name, shallow=False), name
