"""Imports flow one way (experiments → envs → social_affect) and heavy libraries stay put."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NUMPY_CORE = {
    "model",
    "inference",
    "planning",
    "emotion",
    "agent",
    "scenarios",
    "seeding",
    "narrative",
    "validation",
    "social",
    "population",
    "__init__",
}
ALLOWED_THIRD_PARTY = {
    "worlds": {"numpy", "networkx"},
    "traces": {"numpy", "pandas", "pyarrow"},
    "metrics": {"numpy", "pandas"},
    "plotting": {"numpy", "matplotlib", "pandas"},
}
FIRST_PARTY = {"social_affect", "envs", "experiments"}
# the batched step pins its small BLAS products to one thread
EXTRA_THIRD_PARTY = {"population": {"threadpoolctl"}}


def top_level_imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _runtime_imports(path: Path) -> set[str]:
    """Imports outside ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text())
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for child in ast.walk(node):
                skipped.add(id(child))
    names = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _stdlib() -> set[str]:
    import sys

    return set(sys.stdlib_module_names) | {"__future__"}


@pytest.mark.parametrize(
    "path", sorted((ROOT / "social_affect").glob("*.py")), ids=lambda p: p.stem
)
def test_library_modules_import_only_what_their_layer_allows(path):
    third_party = _runtime_imports(path) - _stdlib()
    assert not third_party & {"envs", "experiments"}, f"{path.name} imports upwards"
    assert path.stem in NUMPY_CORE | set(ALLOWED_THIRD_PARTY), (
        f"{path.name} is in no layer: add it to NUMPY_CORE or ALLOWED_THIRD_PARTY"
    )
    allowed = {"numpy"} if path.stem in NUMPY_CORE else ALLOWED_THIRD_PARTY[path.stem]
    allowed = allowed | EXTRA_THIRD_PARTY.get(path.stem, set())
    assert third_party <= allowed, f"{path.name} imports {third_party - allowed}"


@pytest.mark.parametrize("path", sorted((ROOT / "envs").glob("*.py")), ids=lambda p: p.stem)
def test_envs_never_import_experiments(path):
    assert "experiments" not in top_level_imports(path)


def test_networkx_enters_the_core_only_through_worlds():
    users = {
        p.stem for p in (ROOT / "social_affect").glob("*.py") if "networkx" in _runtime_imports(p)
    }
    assert users <= {"worlds"}
