"""The architecture as rules over the import graph that Python's ``ast`` gives.

``import_graph()`` parses every ``.py`` under ``sim/``, ``learning/``, ``planners/`` and
``mjpath/`` (nothing is imported or run) into ``{module: Module}``: each module's imports
(function-level and ``TYPE_CHECKING`` ones too: they are dependencies all the same), its
attribute uses on imported modules, its length and its docstring. ``from X import Y``
resolves to the module ``X.Y`` when that is a module of the tree, relative imports too.

Each rule is a function ``graph -> [violation, ...]`` so that a sibling test can feed it a
small synthetic graph that breaks it and show it fails; the tree test then holds the real
graph to every rule. A known exception (a file another developer owns) is an explicit
entry of ``KNOWN``: the tree test also fails once the exception is gone, so the list
cannot outlive the problem it names.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from tests.conftest import REPO

ROOTS = ("sim", "learning", "planners", "mjpath")
MAX_LINES = 400
#: the adapters: gymnasium envs and the dm_control suite
ADAPTERS = ("sim.envs", "sim.suite")
#: ``import sim`` registers the gymnasium ids (sim/__init__.py imports sim.envs): the
#: package root is the adapters' front door, not a domain module that depends on them
ADAPTER_IMPORTERS = frozenset({"sim"})
#: third-party packages that only learning/ may import (experiment infrastructure)
LEARNING_ONLY = ("ray", "tensorboard", "torch.utils.tensorboard")


@dataclass(frozen=True)
class Use:
    """One dependency: ``target`` is a dotted module (of the tree or not); ``name`` is what
    was taken from it (``from target import name``, or ``alias.name`` attribute use) or
    ``None`` for a whole-module import."""

    target: str
    name: str | None
    line: int


@dataclass
class Module:
    uses: list[Use] = field(default_factory=list)
    lines: int = 1
    doc: str | None = "doc"
    package: bool = False  # an __init__.py
    #: names the module binds at its top level by ``from X import name``: name -> X
    imported: dict[str, str] = field(default_factory=dict)


Graph = dict[str, Module]


def _module_name(path: Path, repo: Path) -> tuple[str, bool]:
    parts = path.relative_to(repo).with_suffix("").parts
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute) and (head := _dotted(node.value)) is not None:
        return f"{head}.{node.attr}"
    return None


def _parse(name: str, package: bool, source: str, modules: set[str]) -> Module:
    tree = ast.parse(source)
    here = name if package else name.rpartition(".")[0]
    uses: list[Use] = []
    bound: dict[str, str] = {}  # local name -> the tree module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                uses.append(Use(alias.name, None, node.lineno))
                if alias.asname:
                    bound[alias.asname] = alias.name
                else:
                    head = alias.name.split(".")[0]
                    bound[head] = head
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[: len(here.split(".")) - node.level + 1]
                source_mod = ".".join(base + ([node.module] if node.module else []))
            else:
                source_mod = node.module or ""
            for alias in node.names:
                sub = f"{source_mod}.{alias.name}"
                if sub in modules:
                    uses.append(Use(sub, None, node.lineno))
                    bound[alias.asname or alias.name] = sub
                else:
                    uses.append(Use(source_mod, alias.name, node.lineno))
    # attribute uses on names bound to modules: `scene._number`, `sim.core.scene._number`
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and (chain := _dotted(node.value)) is not None:
            head, _, rest = chain.partition(".")
            if head in bound:
                target = bound[head] + (f".{rest}" if rest else "")
                if target in modules:
                    uses.append(Use(target, node.attr, node.lineno))
    imported = {}
    top = list(tree.body)
    while top:  # module level, through if/try blocks but not into functions or classes
        node = top.pop()
        if isinstance(node, ast.If | ast.Try):
            top += node.body + node.orelse + getattr(node, "finalbody", [])
            top += [s for h in getattr(node, "handlers", []) for s in h.body]
        elif isinstance(node, ast.ImportFrom):
            for use in uses:
                if use.line == node.lineno and use.name is not None:
                    imported[use.name] = use.target
            for alias in node.names:
                if alias.asname and alias.name in imported:
                    imported[alias.asname] = imported.pop(alias.name)
    return Module(uses, len(source.splitlines()), ast.get_docstring(tree), package, imported)


def import_graph(repo: Path = REPO) -> Graph:
    paths = sorted(p for root in ROOTS for p in (repo / root).rglob("*.py"))
    names = {}  # module -> (is a package, path)
    for path in paths:
        name, package = _module_name(path, repo)
        names[name] = (package, path)
    modules = set(names)
    return {
        name: _parse(name, pkg, path.read_text(), modules) for name, (pkg, path) in names.items()
    }


def _under(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def _targets(use: Use) -> list[str]:
    """What a use may name: ``from torch.utils import tensorboard`` is torch.utils.tensorboard."""
    return [use.target] + ([f"{use.target}.{use.name}"] if use.name else [])


def _private(name: str | None) -> bool:
    return bool(name) and name.startswith("_") and not name.startswith("__")


# ---------------------------------------------------------------------------- the rules
# Each returns violations as "module:line: what", sorted; an empty list means the rule holds.


def planners_are_mujoco_free(graph: Graph) -> list[str]:
    """(a) planners import neither MuJoCo nor sim."""
    return sorted(
        {
            f"{mod}:{use.line}: imports {use.target}"
            for mod, info in graph.items()
            if _under(mod, "planners")
            for use in info.uses
            if _under(use.target, "mujoco")
            or _under(use.target, "sim")
            or _under(use.target, "dm_control")
        }
    )


def sim_is_below_learning(graph: Graph) -> list[str]:
    """(b) sim imports neither learning nor mjpath."""
    return sorted(
        {
            f"{mod}:{use.line}: imports {use.target}"
            for mod, info in graph.items()
            if _under(mod, "sim")
            for use in info.uses
            if _under(use.target, "learning") or _under(use.target, "mjpath")
        }
    )


def adapters_are_leaves_of_sim(graph: Graph) -> list[str]:
    """(c) sim/envs and sim/suite.py are adapters that no other module in sim imports."""

    def adapter(mod: str) -> bool:
        return any(_under(mod, a) for a in ADAPTERS)

    return sorted(
        {
            f"{mod}:{use.line}: imports the adapter {use.target}"
            for mod, info in graph.items()
            if _under(mod, "sim") and not adapter(mod) and mod not in ADAPTER_IMPORTERS
            for use in info.uses
            if adapter(use.target)
        }
    )


def cycles(graph: Graph) -> list[list[str]]:
    """One cycle ``[a, b, ..., a]`` through each strongly connected component of more than
    one module of the tree (Tarjan), components in sorted order."""
    edges = {
        mod: sorted({u.target for u in info.uses if u.target in graph and u.target != mod})
        for mod, info in graph.items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def connect(v: str) -> None:  # Tarjan, iteratively (the graph is a few hundred deep)
        work = [(v, iter(edges[v]))]
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        while work:
            node, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(edges[w])))
                    break
                if w in on_stack:
                    low[node] = min(low[node], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    if len(comp) > 1:
                        components.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            connect(v)

    out = []
    for comp in sorted(components):
        # one concrete cycle: breadth-first from the first member back to itself inside comp
        start, members = comp[0], set(comp)
        parent: dict[str, str] = {}
        frontier = [start]
        while frontier and start not in parent:
            nxt = []
            for node in frontier:
                for w in edges[node]:
                    if w in members and w not in parent:
                        parent[w] = node
                        nxt.append(w)
            frontier = nxt
        path = [start]
        while (prev := parent[path[-1]]) != start:
            path.append(prev)
        out.append([start, *reversed(path[1:]), start])
    return out


def no_import_cycles(graph: Graph) -> list[str]:
    """(d) no import cycle among modules."""
    return [" -> ".join(cycle) for cycle in cycles(graph)]


def no_private_names_cross_modules(graph: Graph) -> list[str]:
    """(e) no module imports another module's _private name of the tree (``from a import _b``
    or ``a._b`` on an imported module). A private submodule may be imported from inside its
    own package."""
    out = set()
    for mod, info in graph.items():
        for use in info.uses:
            if use.target == mod or use.target not in graph:
                continue
            if _private(use.name):
                out.add(f"{mod}:{use.line}: {use.target}.{use.name}")
            elif use.name is None:
                package, _, leaf = use.target.rpartition(".")
                if _private(leaf) and not _under(mod, package):
                    out.add(f"{mod}:{use.line}: {use.target}")
    return sorted(out)


def modules_are_short(graph: Graph) -> list[str]:
    """(f) no library module over MAX_LINES lines."""
    return sorted(
        f"{mod}: {info.lines} lines" for mod, info in graph.items() if info.lines > MAX_LINES
    )


def experiment_tools_stay_in_learning(graph: Graph) -> list[str]:
    """(g) Ray and TensorBoard are imported only under learning/."""
    return sorted(
        {
            f"{mod}:{use.line}: imports {t}"
            for mod, info in graph.items()
            if not _under(mod, "learning")
            for use in info.uses
            for t in _targets(use)
            if any(_under(t, lib) for lib in LEARNING_ONLY)
        }
    )


def packages_say_what_they_hold(graph: Graph) -> list[str]:
    """(h) each package's __init__.py has a docstring."""
    return sorted(
        f"{mod}: __init__.py has no docstring"
        for mod, info in graph.items()
        if info.package and not (info.doc or "").strip()
    )


def names_come_from_home(graph: Graph) -> list[str]:
    """(i) no shims: a name is imported from the module that defines it, not from one that
    itself imported it (``from harness import LatticePlannerPolicy`` where the harness took
    it from planner_policies)."""
    return sorted(
        {
            f"{mod}:{use.line}: {use.name} from {use.target}, "
            f"whose home is {graph[use.target].imported[use.name]}"
            for mod, info in graph.items()
            for use in info.uses
            if use.target in graph and use.target != mod and use.name in graph[use.target].imported
        }
    )


RULES = {
    "planners": planners_are_mujoco_free,
    "layers": sim_is_below_learning,
    "adapters": adapters_are_leaves_of_sim,
    "cycles": no_import_cycles,
    "private": no_private_names_cross_modules,
    "length": modules_are_short,
    "learning-only": experiment_tools_stay_in_learning,
    "docstrings": packages_say_what_they_hold,
    "shims": names_come_from_home,
}


#: rule -> violations left in files other developers own, each with why. The tree test
#: fails if one of these is no longer a violation: delete the entry then.
KNOWN: dict[str, dict[str, str]] = {
    "planners": {},
    "layers": {},
    "adapters": {},
    "cycles": {},
    "private": {},
    "length": {},
    "learning-only": {},
    "docstrings": {},
    "shims": {},
}


# ---------------------------------------------------------------------------- the tree


@pytest.fixture(scope="module")
def graph() -> Graph:
    return import_graph()


def test_the_graph_sees_the_tree(graph):
    # guards the walk itself: an empty or unresolved graph would pass every rule
    assert len(graph) > 150
    assert graph["sim.core"].package and not graph["sim.core.scene"].package
    uses = graph["sim.envs.uav_grid"].uses
    assert any(u.target == "sim.uav.task" for u in uses), uses
    assert any(u.target.startswith("mujoco") for m in graph.values() for u in m.uses)
    assert graph["learning.evaluation.harness"].imported["TrialResult"] == (
        "learning.evaluation.trial"
    )


def against_known(found: list[str], known: dict[str, str]) -> tuple[list[str], list[str]]:
    """(violations no known entry covers, known entries that cover no violation). An entry
    covers a violation that starts with it once the line number is dropped (``mod:12: x`` is
    ``mod: x``), so an owner's edits elsewhere in the file do not break the list."""
    bare = [re.sub(r"^([\w.]+):\d+:", r"\1:", v) for v in found]
    new = [v for v, b in zip(found, bare, strict=True) if not any(b.startswith(k) for k in known)]
    stale = [k for k in known if not any(b.startswith(k) for b in bare)]
    return new, stale


@pytest.mark.parametrize("rule", RULES)
def test_the_tree_keeps_the_rule(graph, rule):
    new, stale = against_known(RULES[rule](graph), KNOWN[rule])
    assert not new, f"{RULES[rule].__doc__}\n" + "\n".join(new)
    assert not stale, f"known exceptions no longer needed, delete them from KNOWN: {stale}"


def test_a_known_exception_that_is_fixed_fails():
    known = {"sim.a: x": "owned elsewhere"}
    assert against_known(["sim.a:3: x", "sim.b:1: y"], known) == (["sim.b:1: y"], [])
    assert against_known(["sim.a:9: x from y"], known) == ([], [])  # the line may move
    assert against_known(["sim.a:3: z"], known) == (["sim.a:3: z"], ["sim.a: x"])
    assert against_known([], known) == ([], ["sim.a: x"])


# ---------------------------------------------------------------------------- the siblings
# A small graph breaking each rule, and the same graph without the break, so each rule is
# seen to fail and to pass.


def _graph(**modules: list[tuple[str, str | None]] | Module) -> Graph:
    """``_graph(**{"a.b": [("mujoco", None)]})``: module -> [(target, name)], lines 10."""
    return {
        name: spec if isinstance(spec, Module) else Module([Use(t, n, 1) for t, n in spec], 10)
        for name, spec in modules.items()
    }


def test_planners_rule_fails_on_mujoco_or_sim():
    assert planners_are_mujoco_free(_graph(**{"planners.a": [("mujoco", None)]}))
    assert planners_are_mujoco_free(_graph(**{"planners.a": [("sim.core.world", "World")]}))
    assert not planners_are_mujoco_free(
        _graph(**{"planners.a": [("numpy", None)], "sim.a": [("mujoco", None)]})
    )


def test_layers_rule_fails_when_sim_imports_learning_or_mjpath():
    assert sim_is_below_learning(_graph(**{"sim.a": [("learning.dqn.config", "DQNConfig")]}))
    assert sim_is_below_learning(_graph(**{"sim.a.b": [("mjpath.cli", None)]}))
    assert not sim_is_below_learning(_graph(**{"learning.a": [("sim.a", None)], "sim.a": []}))


def test_adapters_rule_fails_when_sim_imports_an_env():
    assert adapters_are_leaves_of_sim(_graph(**{"sim.cubli.a": [("sim.envs.cubli", None)]}))
    assert adapters_are_leaves_of_sim(_graph(**{"sim.core.a": [("sim.suite", "load")]}))
    ok = _graph(**{
        "sim.envs.a": [("sim.envs.b", None), ("sim.core.a", None)],
        "sim.suite": [("sim.envs.a", None)],
        "sim": [("sim.envs", None)],
        "learning.a": [("sim.envs.a", None)],
    })  # fmt: skip
    assert not adapters_are_leaves_of_sim(ok)


def test_cycle_rule_fails_and_names_the_cycle():
    g = _graph(a=[("b", None)], b=[("c", "f")], c=[("a", None), ("d", None)], d=[])
    assert no_import_cycles(g) == ["a -> b -> c -> a"]
    del g["c"].uses[0]
    assert not no_import_cycles(g)
    # two separate cycles are both reported
    g = _graph(a=[("b", None)], b=[("a", None)], c=[("d", None)], d=[("c", None)])
    assert no_import_cycles(g) == ["a -> b -> a", "c -> d -> c"]


def test_private_rule_fails_on_a_private_import_or_attribute():
    g = _graph(**{"sim.a": [], "sim.b": [("sim.a", "_number")]})
    assert no_private_names_cross_modules(g) == ["sim.b:1: sim.a._number"]
    g = _graph(**{"sim.a._k": [], "sim.b": [("sim.a._k", None)]})
    assert no_private_names_cross_modules(g)  # a private module from outside its package
    ok = _graph(**{
        "sim.a": [], "sim.a._k": [], "sim.a.b": [("sim.a._k", None), ("sim.a", "__version__")],
        "sim.c": [("torch", "_foreach_add")],  # not the tree's own
    })  # fmt: skip
    assert not no_private_names_cross_modules(ok)


def test_length_rule_fails_on_a_long_module():
    assert modules_are_short({"sim.a": Module(lines=MAX_LINES + 1)}) == ["sim.a: 401 lines"]
    assert not modules_are_short({"sim.a": Module(lines=MAX_LINES)})


def test_learning_only_rule_fails_on_ray_or_tensorboard_elsewhere():
    assert experiment_tools_stay_in_learning(_graph(**{"sim.a": [("ray", None)]}))
    assert experiment_tools_stay_in_learning(_graph(**{"mjpath.a": [("ray.tune", "Tuner")]}))
    assert experiment_tools_stay_in_learning(_graph(**{"sim.a": [("torch.utils", "tensorboard")]}))
    assert experiment_tools_stay_in_learning(_graph(**{"sim.a": [("tensorboard", None)]}))
    ok = _graph(**{"learning.a.b": [("ray", None), ("torch.utils.tensorboard", None)],
                   "sim.a": [("torch.utils", "data")]})  # fmt: skip
    assert not experiment_tools_stay_in_learning(ok)


def test_docstring_rule_fails_on_a_bare_package():
    assert packages_say_what_they_hold({"sim.a": Module(doc=None, package=True)})
    assert packages_say_what_they_hold({"sim.a": Module(doc="  ", package=True)})
    assert not packages_say_what_they_hold(
        {"sim.a": Module(doc="Holds a.", package=True), "sim.b": Module(doc=None)}
    )


def test_shim_rule_fails_on_a_name_taken_through_a_module_that_imported_it():
    g = {
        "a.home": Module(),
        "a.shim": Module([Use("a.home", "Thing", 1)], imported={"Thing": "a.home"}),
        "a.user": Module([Use("a.shim", "Thing", 3), Use("a.shim", "own", 4)]),
    }
    assert names_come_from_home(g) == ["a.user:3: Thing from a.shim, whose home is a.home"]
    g["a.user"].uses = [Use("a.home", "Thing", 3)]
    assert not names_come_from_home(g)


def test_the_parser_resolves_imports(tmp_path):
    # the graph builder itself, on a small tree: relative imports, submodules, attributes
    for rel, text in {
        "sim/__init__.py": '"""S."""',
        "sim/core/__init__.py": "",
        "sim/core/scene.py": "def _number(): ...",
        "sim/arm/__init__.py": "",
        "sim/arm/scene.py": (
            "from ..core import scene\n"
            "from ..core.scene import _number\n"
            "import sim.core.scene as sc\n"
            "def f():\n"
            "    from sim.core import scene as s2\n"
            "    return sc._short, s2._x, scene.ok\n"
        ),
    }.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    for root in ROOTS[1:]:
        (tmp_path / root).mkdir()
    g = import_graph(tmp_path)
    assert set(g) == {"sim", "sim.core", "sim.core.scene", "sim.arm", "sim.arm.scene"}
    uses = {(u.target, u.name) for u in g["sim.arm.scene"].uses}
    assert {("sim.core.scene", None), ("sim.core.scene", "_number")} <= uses
    assert {("sim.core.scene", "_short"), ("sim.core.scene", "_x")} <= uses
    assert g["sim.core"].doc is None and g["sim"].doc == "S."
    assert no_private_names_cross_modules(g) == [
        "sim.arm.scene:2: sim.core.scene._number",
        "sim.arm.scene:6: sim.core.scene._short",
        "sim.arm.scene:6: sim.core.scene._x",
    ]
    assert packages_say_what_they_hold(g) == [
        "sim.arm: __init__.py has no docstring",
        "sim.core: __init__.py has no docstring",
    ]
