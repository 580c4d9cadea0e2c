"""docs/model.md keeps every section the code and the docs cite (a lost section fails here)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# arabic section numbers are docs/model.md's; the paper's sections are roman (§II, §III.A.1)
CITATION = re.compile(r"§(\d+(?:\.\d+)?[a-z]?)")
HEADING = re.compile(r"^#{2,4} (\d+(?:\.\d+)?[a-z]?)\.? ", re.M)


def model_sections() -> set[str]:
    return set(HEADING.findall((ROOT / "docs" / "model.md").read_text()))


def citing_files() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "pipelines").glob("*.py"))]
    src = ROOT / "src" / "pso_payload"
    files += sorted(src.rglob("*.py")) + sorted(src.rglob("*.j2"))
    return files


def test_docs_model_has_its_numbered_sections_in_order():
    numbers = [int(m.split(".")[0].rstrip("abcdefgh")) for m in HEADING.findall((ROOT / "docs" / "model.md").read_text())
               if "." not in m and not m[-1].isalpha()]
    assert numbers == list(range(1, max(numbers) + 1)), f"docs/model.md top-level sections: {numbers}"


def test_every_cited_model_section_exists():
    sections = model_sections()
    missing = {}
    for path in citing_files():
        for ref in CITATION.findall(path.read_text(encoding="utf-8")):
            if ref not in sections:
                missing.setdefault(ref, []).append(str(path.relative_to(ROOT)))
    assert not missing, f"cited but not a heading of docs/model.md: {missing}"
