"""The README's quick start runs as written (documentation that cannot drift)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_quick_start_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)
    assert blocks, "the README has no python block"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile("\n".join(blocks), str(README), "exec"), namespace)
    assert (tmp_path / "ct_pd.png").stat().st_size > 0
    assert (tmp_path / "ct_pd.npz").stat().st_size > 0
    result = namespace["result"]
    assert result.status == "completed"  # type: ignore[attr-defined]
    assert abs(result.tau).max() <= 35.0  # type: ignore[attr-defined]


def test_readme_names_the_two_setup_commands() -> None:
    text = README.read_text()
    assert "make demo" in text
    assert "make test" in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert "make test" in ci
