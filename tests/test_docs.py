"""The code on docs/api.md runs as written, block after block, in a fresh folder."""

import os
import re
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_the_api_page_runs(tmp_path, capsys):
    text = (DOCS / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert len(blocks) >= 6
    namespace: dict = {}
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        for number, block in enumerate(blocks, start=1):
            exec(compile(block, f"docs/api.md, block {number}", "exec"), namespace)
    finally:
        os.chdir(here)
    printed = capsys.readouterr().out
    assert "4 (4, 401, 18) 1.0" in printed
    assert (tmp_path / "swim-notebook" / "report.html").exists()
