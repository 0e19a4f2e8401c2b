"""The package layout: layers that import only downwards, no import cycles (lazy imports inside
functions included), at most 8 modules at the top, and the flat layout's old module paths as
deprecated aliases (docs/architecture.md)."""
import ast
import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import mbs
from mbs import _aliases

ROOT = Path(mbs.__file__).resolve().parents[1]

# Lowest first: a module may import its own layer and the ones before it.
LAYERS = ["mbs.util", "mbs.excitation", "mbs.physics", "mbs.analysis", "mbs.engines", "mbs", "envs",
          "studies"]


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for top in ("mbs", "envs", "studies"):
        for p in sorted((ROOT / top).rglob("*.py")):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            if is_pkg:
                parts.pop()
            out[".".join(parts)] = (p, is_pkg)
    return out


MODULES = _modules()


def _imports(name: str) -> set[str]:
    """The project modules that ``name`` imports anywhere in its source (function bodies too).
    ``from P import x`` counts as importing P.x where that is a module, else P; the parents that
    Python imports on the way are not counted (a package is set up before its modules)."""
    path, is_pkg = MODULES[name]
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = ".".join(base[:len(base) - node.level + 1])
                mod = pkg + ("." + node.module if node.module else "")
            else:
                mod = node.module
            subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in MODULES]
            targets = subs if len(subs) == len(node.names) else subs + [mod]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant)):
            targets = [node.args[0].value]
        else:
            continue
        for t in targets:
            if t and t.split(".")[0] in ("mbs", "envs", "studies") and t != name:
                found.add(t)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def _layer(name: str) -> int:
    best = max((p for p in LAYERS if name == p or name.startswith(p + ".")), key=len)
    return LAYERS.index(best)


def test_every_import_resolves_to_a_module():
    missing = {(m, t) for m, ts in GRAPH.items() for t in ts
               if t not in MODULES and t not in _aliases.MOVED}
    assert not missing


def test_no_module_imports_a_deprecated_path():
    assert not {(m, t) for m, ts in GRAPH.items() for t in ts if t in _aliases.MOVED}


def test_lower_layers_never_import_higher_ones():
    upward = [(m, t) for m, ts in GRAPH.items() for t in ts if t in MODULES
              and _layer(t) > _layer(m)]
    assert not upward, "\n".join(f"{m} ({LAYERS[_layer(m)]}) imports {t} ({LAYERS[_layer(t)]})"
                                 for m, t in upward)


def test_no_import_cycles():
    state, cycles = {}, []

    def visit(u, stack):
        state[u] = 1
        stack.append(u)
        for v in sorted(GRAPH.get(u, ())):
            if v not in MODULES:
                continue
            if state.get(v) == 1:
                cycles.append(stack[stack.index(v):] + [v])
            elif v not in state:
                visit(v, stack)
        stack.pop()
        state[u] = 2

    for u in sorted(GRAPH):
        if u not in state:
            visit(u, [])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_the_checker_sees_lazy_imports_and_cycles():
    """The graph holds imports inside functions (the kind that made the old cycle)."""
    assert "mbs.analysis.results" in GRAPH["mbs.engines.exudyn.system"]
    assert "mbs.engines.spectral" in GRAPH["mbs.engines.registry"]  # lazy, in _builtin()


def test_at_most_eight_modules_at_the_top_and_a_docstring_per_subpackage():
    top = sorted(p.name for p in (ROOT / "mbs").glob("*.py"))
    assert len(top) <= 8, top
    for sub in ("util", "excitation", "physics", "analysis", "engines"):
        doc = ast.get_docstring(ast.parse((ROOT / "mbs" / sub / "__init__.py").read_text()))
        assert doc and "import" in doc.lower(), sub           # says what it may import


def test_old_paths_are_deprecated_aliases_of_the_new_modules():
    for old, new in _aliases.MOVED.items():
        assert old not in MODULES                       # no stale file shadows the alias
        sys.modules.pop(old, None)
        with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
            alias = importlib.import_module(old)
        target = importlib.import_module(new)
        public = [n for n in dir(target) if not n.startswith("_")]
        assert public and all(getattr(alias, n) is getattr(target, n) for n in public), old


def test_aliases_work_the_ways_users_import():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from mbs.model import Scenario                     # noqa: F401  (from old import name)
        from mbs.parameters import Parameters
        import mbs.results as results
        import mbs.contact
        from mbs import vehicle, track
    assert Scenario is mbs.Scenario and Parameters is mbs.Parameters
    assert results.Result is mbs.Result
    assert mbs.contact.hertz_force is importlib.import_module("mbs.physics.contact").hertz_force
    assert vehicle.build_vehicle and track.track_window
    # a write through the alias reaches the module the engines use (monkeypatching keeps working)
    physics_track = importlib.import_module("mbs.physics.track")
    saved = physics_track.TRACK_OPTIONS
    try:
        track.TRACK_OPTIONS = ("x",)
        assert physics_track.TRACK_OPTIONS == ("x",)
    finally:
        physics_track.TRACK_OPTIONS = saved


def test_old_path_warns_at_the_users_import_line(tmp_path):
    """The warning points at the user's code, so Python shows it by default in a script."""
    script = tmp_path / "old.py"
    script.write_text("from mbs.parameters import Parameters\nprint(Parameters().Km1)\n")
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "DeprecationWarning" in r.stderr and "mbs.physics.parameters" in r.stderr
    assert "old.py:1" in r.stderr


def test_public_names_keep_working():
    from mbs import Parameters, Scenario, simulate, Result, ParameterError, SolverError, build  # noqa: F401
    from mbs.engines.exudyn import build_system              # noqa: F401
    from mbs.engines.spectral import evaluate_batch          # noqa: F401
    from envs import evaluate                                # noqa: F401
    from mbs.cli import main
    assert callable(main)


def test_the_study_list_is_the_package_itself():
    """studies.report lists what runs as a study: every script module and __main__ package."""
    from studies.report import study_names
    names = study_names()
    assert {"tradeoffs", "sweep", "reproduce_paper", "motor_rotor"} <= set(names)
    assert "report" not in names and "suspension_tradeoffs" not in names
    for name in names:
        assert importlib.util.find_spec(f"studies.{name}") is not None


def _recipe_blocks() -> list[str]:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    recipes = text.split("## Recipes", 1)[1].split("\n## ", 1)[0]
    return [b.split("```", 1)[0] for b in recipes.split("```python\n")[1:]]


def test_recipes():
    """docs/architecture.md's recipes, followed: its Python blocks run as written (add a metric,
    add an engine), and every Scenario field has what the Scenario recipe lists."""
    import dataclasses
    from mbs.cli import SCENARIO_OPTIONS, _parser
    from mbs.physics.scenario import IGNORED_INPUTS, Scenario
    blocks = _recipe_blocks()
    assert len(blocks) == 2
    for block in blocks:
        exec(compile(block, "docs/architecture.md", "exec"), {})
    names = [f.name for f in dataclasses.fields(Scenario)]
    options = {o.field: o.option for o in SCENARIO_OPTIONS}
    parser_options = {s for a in _parser()._subparsers._group_actions[0].choices["simulate"]._actions
                      for s in a.option_strings}
    assert {r.field for r in IGNORED_INPUTS} <= set(names)
    assert set(Scenario().inputs()) >= set(names)
    without = [n for n in names if n != "params" and n not in options]
    assert not without, f"Scenario fields without a command-line option: {without}"
    assert all(o in parser_options for o in options.values())
