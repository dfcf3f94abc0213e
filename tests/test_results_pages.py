"""docs/results: every page is what its JSON renders (``bench/report.py --check``), and the check
fails for a page edited by hand, a figure changed in the JSON, or a page without JSON. The renderer
runs as a script, as ``make results`` runs it: nothing here imports from bench/."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


def _check(results: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "bench" / "report.py"), "--check", "--results", str(results)],
                          capture_output=True, text=True, timeout=120)


def test_committed_pages_match_their_json():
    assert sorted(RESULTS.glob("*.json")), "docs/results holds no result"
    out = _check(RESULTS)
    assert out.returncode == 0, out.stdout + out.stderr
    for js in RESULTS.glob("*.json"):
        assert (RESULTS / f"{js.stem}.md").is_file(), js
        doc = json.loads(js.read_text())
        assert doc.get("command", "").startswith("python "), f"{js.name}: no command that remakes it"
    for md in RESULTS.glob("*.md"):
        assert md.name == "README.md" or (RESULTS / f"{md.stem}.json").is_file(), f"{md.name} has no JSON"


def test_the_check_fails_for_a_hand_edit_a_changed_figure_and_an_orphan(tmp_path):
    work = tmp_path / "results"
    shutil.copytree(RESULTS, work)
    assert _check(work).returncode == 0
    page = next(p for p in sorted(work.glob("*.md")) if p.name != "README.md")
    page.write_text(page.read_text().replace("|", "| ", 1))
    out = _check(work)
    assert out.returncode == 1 and page.name in out.stdout
    shutil.copy(RESULTS / page.name, page)
    js = next(p for p in sorted(work.glob("*.json")) if "commit" in json.loads(p.read_text()))
    page = work / f"{js.stem}.md"
    doc = json.loads(js.read_text())
    doc["commit"] = "0000000"
    js.write_text(json.dumps(doc))
    out = _check(work)
    assert out.returncode == 1 and page.name in out.stdout
    shutil.copy(RESULTS / js.name, js)
    (work / "typed_by_hand.md").write_text("# 0.123\n")
    out = _check(work)
    assert out.returncode == 1 and "typed_by_hand.md" in out.stdout and "no JSON" in out.stdout
