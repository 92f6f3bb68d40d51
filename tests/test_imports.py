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
    "spec",
    "tracked",
    "tracked_paths",
    "temporal",
    "mood",
    "population",
    "precision",
    "learning",
    "__init__",
}
ALLOWED_THIRD_PARTY = {
    "worlds": {"numpy", "networkx"},
    "traces": {"numpy", "pandas", "pyarrow"},
    "metrics": {"numpy", "pandas", "scipy"},
    "plotting": {"numpy", "matplotlib", "pandas"},
    "fit": {"numpy", "scipy"},
    "jit": {"numba"},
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


LIBRARY = ROOT / "social_affect"


def _layer(path: Path) -> str:
    """A module's layer: its own name, or the name of the package it is in.

    Every module of a package (``metrics/sync.py``, ``plotting/__init__.py``) takes the
    package's rule, so splitting a module into a package keeps its imports in check.
    """
    parts = path.relative_to(LIBRARY).parts
    return parts[0] if len(parts) > 1 else path.stem


LIBRARY_MODULES = sorted(LIBRARY.rglob("*.py"))


def _module_id(path: Path) -> str:
    return str(path.relative_to(LIBRARY).with_suffix(""))


def test_a_module_of_a_package_takes_the_packages_layer():
    assert _layer(LIBRARY / "metrics" / "sync.py") == "metrics"
    assert _layer(LIBRARY / "plotting" / "__init__.py") == "plotting"
    assert _layer(LIBRARY / "traces.py") == "traces"
    assert {_layer(p) for p in LIBRARY_MODULES} >= {"metrics", "plotting"}


@pytest.mark.parametrize("path", LIBRARY_MODULES, ids=_module_id)
def test_library_modules_import_only_what_their_layer_allows(path):
    layer = _layer(path)
    third_party = _runtime_imports(path) - _stdlib()
    assert not third_party & {"envs", "experiments"}, f"{_module_id(path)} imports upwards"
    assert layer in NUMPY_CORE | set(ALLOWED_THIRD_PARTY), (
        f"{_module_id(path)} is in no layer: add {layer!r} to NUMPY_CORE or ALLOWED_THIRD_PARTY"
    )
    allowed = {"numpy"} if layer in NUMPY_CORE else ALLOWED_THIRD_PARTY[layer]
    allowed = allowed | EXTRA_THIRD_PARTY.get(layer, set())
    assert third_party <= allowed, f"{_module_id(path)} imports {third_party - allowed}"


@pytest.mark.parametrize("path", sorted((ROOT / "envs").glob("*.py")), ids=lambda p: p.stem)
def test_envs_never_import_experiments(path):
    assert "experiments" not in top_level_imports(path)


def test_networkx_enters_the_core_only_through_worlds():
    users = {_layer(p) for p in LIBRARY_MODULES if "networkx" in _runtime_imports(p)}
    assert users <= {"worlds"}
