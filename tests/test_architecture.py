"""The package layout (docs/architecture.md): stages as subpackages, no import cycles, no private names
imported across modules, modules small enough to read in one sitting."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "pso_payload"
MODULES = sorted(p for p in PKG.rglob("*.py") if "conf" not in p.parts)
MAX_LINES = 400
STAGES = ("sim", "optim", "pipeline", "report")
# stage -> stages it may import (the data flow: sim -> optim -> pipeline -> report)
ALLOWED = {"sim": set(), "optim": set(), "pipeline": {"sim", "optim"}, "report": {"sim", "optim", "pipeline"}}


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path) -> list[tuple[str, list[str]]]:
    """(absolute module, imported names) of every import in ``path``, function-level ones included."""
    tree = ast.parse(path.read_text())
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((mod, [a.name for a in node.names]))
    return out


def graph() -> dict[str, set[str]]:
    names = {module_name(p) for p in MODULES}
    g = {}
    for p in MODULES:
        deps = set()
        for mod, items in imports(p):
            for cand in [mod] + [f"{mod}.{i}" for i in items]:
                if cand in names and cand != module_name(p):
                    deps.add(cand)
        g[module_name(p)] = deps
    return g


def test_the_tree_shows_the_stages():
    for stage in STAGES:
        assert (PKG / stage / "__init__.py").is_file(), stage
    flat = sorted(p.name for p in PKG.glob("*.py") if p.name != "__init__.py")
    assert set(flat) <= {"run.py", "runs.py", "view.py", "evaluate.py", "study.py"}, f"top-level modules are entry points only: {flat}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_modules_are_small(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(PKG)} has {n} lines (> {MAX_LINES}): split it"


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the directed graph ``g`` (depth-first search), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(g.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state and (c := visit(d)):
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(g):
        if m not in state and (c := visit(m)):
            return c
    return None


def test_cycle_finder():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle():
    cycle = find_cycle(graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_private_name_is_imported_across_modules():
    bad = []
    for p in MODULES:
        for mod, items in imports(p):
            if mod.startswith("pso_payload"):
                bad += [f"{module_name(p)}: {mod}.{i}" for i in items if i.startswith("_") and i != "__version__"]
    assert not bad, bad


def test_stages_depend_only_downstream():
    bad = []
    for m, deps in graph().items():
        parts = m.split(".")
        if len(parts) < 3 or parts[1] not in STAGES:
            continue
        for d in deps:
            dp = d.split(".")
            if len(dp) >= 2 and dp[1] in STAGES and dp[1] != parts[1] and dp[1] not in ALLOWED[parts[1]]:
                bad.append(f"{m} -> {d}")
    assert not bad, bad


REPORT = PKG / "report"
REPORT_STUDIES = ("paper", "budget", "generalise", "reference", "leader_limits", "planners")


def test_the_report_is_a_framework_and_one_folder_per_study():
    folders = sorted(p.name for p in REPORT.iterdir() if (p / "__init__.py").is_file())
    assert folders == sorted(("core", *REPORT_STUDIES)), folders
    flat = sorted(p.name for p in REPORT.glob("*.py"))
    assert flat == ["__init__.py", "__main__.py"], f"report modules belong in core/ or a study folder: {flat}"


def test_report_studies_import_core_and_not_each_other():
    """report/core imports no study; a study imports core and its own modules only (``report/__main__`` is the paper
    report's entry point)."""
    bad = []
    for m, deps in graph().items():
        parts = m.split(".")
        if parts[:2] != ["pso_payload", "report"] or len(parts) < 3 or parts[2] == "__main__":
            continue
        for d in deps:
            dp = d.split(".")
            if dp[:2] == ["pso_payload", "report"] and len(dp) >= 3 and dp[2] not in ("core", parts[2]):
                bad.append(f"{m} -> {d}")
    assert not bad, bad
