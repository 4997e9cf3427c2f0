"""The engine is the physics only: no module of it imports a front-end library or the explorer,
not even inside a function (progress is a callback; DataFrames are explorer.tables)."""

from __future__ import annotations

import ast
from pathlib import Path

ENGINE = Path(__file__).resolve().parent.parent / "engine"
FRONT_END = {"viser", "rerun", "trimesh", "tqdm", "pandas", "matplotlib", "explorer"}


def imported_packages(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_no_engine_module_imports_a_front_end_library():
    modules = sorted(ENGINE.glob("*.py"))
    assert len(modules) > 20
    offenders = {path.name: sorted(imported_packages(path) & FRONT_END) for path in modules}
    assert {name: found for name, found in offenders.items() if found} == {}


def test_the_check_sees_imports_inside_functions(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text("def f():\n    import tqdm\n    from pandas import DataFrame\n")
    assert imported_packages(sample) & FRONT_END == {"tqdm", "pandas"}


def test_the_engine_exports_what_a_notebook_needs():
    """Every name in engine.__all__ resolves to the object of its module; importing the package alone
    loads none of them (so `vbi --version` and error paths stay light)."""
    import subprocess
    import sys

    import engine

    for name in engine.__all__:
        assert getattr(engine, name) is not None, name
    from engine.scenario import run_scenario
    assert engine.run_scenario is run_scenario
    code = "import sys, engine; print('engine.kernel' in sys.modules, 'numba' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["False", "False"]


def test_every_export_is_its_module_object_even_after_every_submodule_is_imported():
    """A submodule, once imported, becomes an attribute of the package: were one named like an export
    (``engine.simulate`` was), ``from engine import simulate`` would give the module, not the function.
    Checked in a fresh process that first imports every module of the engine, then every export."""
    import subprocess
    import sys

    code = """
import importlib, pkgutil, types, engine
for module in pkgutil.iter_modules(engine.__path__):
    importlib.import_module('engine.' + module.name)
wrong = [name for name in engine.__all__
         if isinstance(getattr(engine, name), types.ModuleType)
         or getattr(engine, name) is not getattr(importlib.import_module('engine.' + engine._EXPORTS[name]), name)]
print(' '.join(wrong) or 'none')
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["none"], done.stdout
