"""The export benchmark runs in quick mode and reports sizes and times; speed is not tested."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_export.py"


def test_export_benchmark_reports_size_frames_and_time_per_reference_style(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("bench_export", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        report = tmp_path / "export.json"
        assert module.main(["--quick", "--robot", "planar2dof", "--json", str(report)]) == 0
    finally:
        del sys.modules[spec.name]
    rows = json.loads(report.read_text())
    assert [row["reference"] for row in rows] == ["trace", "ghost"]
    for row in rows:
        assert row["frames"] == 16  # 0.5 s at 30 frames/s, both ends
        assert row["size_mb"] > 0.5  # meshcat's viewer script alone is ~1 MB
        assert row["export_s"] > 0
    assert "planar2dof" in capsys.readouterr().out
