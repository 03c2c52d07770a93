"""The layers, as rules on the imports (docs/architecture.md).

1. Packages point one way: ``common`` (the ground floor) imports none of ours and every
   package may use it; ``hal`` imports no other, ``vision`` only ``hal``, ``camera_ctl``
   ``hal`` and ``vision``, ``bioloid`` all three; ``rtdb`` none, and any may use it.
2. The simulator (``hal.sim``) and the emulated devices (``hal.emulated``) implement the HAL's
   protocols; robot-side code never reaches them, through any chain of imports. Only the
   command-line tools, the simulator's scoring, the pytest plugin, and the tests, benchmarks,
   tools and docs scripts do; each module listed as one does.
3. The world and sensor simulation does not import the emulated devices (the devices are fed
   by the simulator, not the other way round).
4. No import cycle anywhere, at any depth (imports inside functions count too).
5. ``vision``'s detection core imports none of its wings: the frame server (``vision.serve``),
   the scoring (``vision.evaluation``) and the command (``vision.cli``) build on it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("common", "hal", "vision", "camera_ctl", "bioloid", "rtdb")
ALLOWED = {
    "common": {"common"},
    "rtdb": {"common", "rtdb"},
    "hal": {"common", "hal"},
    "vision": {"common", "hal", "vision", "rtdb"},
    "camera_ctl": {"common", "hal", "vision", "camera_ctl", "rtdb"},
    "bioloid": {"common", "hal", "vision", "camera_ctl", "bioloid", "rtdb"},
}
SIMULATOR = ("hal.sim", "hal.emulated")
#: Modules of the packages that may use the simulator: they are not robot-side.
SIMULATOR_USERS = {
    "hal.testing",  # the pytest plugin: emulated devices for other people's tests
    "vision.cli",  # the vision command (and its __main__), which holds vision eval:
    "vision.cli.__main__",
    "vision.cli.evaluation",  # vision eval names scenarios
    "vision.evaluation.evaluate",  # scores against ground truth
    "bioloid.cli",  # bioloid emulate serves an emulated bus
    "bioloid.simulated_run",  # the robot's loop closed through the simulator
}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def all_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


MODULES = all_modules()


def imports_of(path: Path) -> set[str]:
    """The modules of ours that ``path`` imports (``from a.b import c`` names ``a.b.c`` when
    that is a module, else ``a.b``)."""
    tree = ast.parse(path.read_text())
    own = module_name(path)
    package = own if path.name == "__init__.py" else own.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in MODULES else base)
    return {name for name in found if name.split(".")[0] in PACKAGES}


GRAPH = {name: imports_of(path) for name, path in MODULES.items()}


def inside(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


@pytest.mark.parametrize("package", PACKAGES)
def test_imports_point_one_way(package):
    for name, targets in GRAPH.items():
        if name.split(".")[0] != package:
            continue
        wrong = {t.split(".")[0] for t in targets} - ALLOWED[package]
        assert not wrong, f"{name} imports {', '.join(sorted(wrong))}"


def reached_from(name: str) -> dict[str, str]:
    """Every module ``name`` reaches through its imports, each with the module that imports
    it on the way (the simulator's own imports are not followed)."""
    via: dict[str, str] = {}
    todo = [name]
    while todo:
        here = todo.pop()
        for target in GRAPH.get(here, ()):
            if target not in via and target != name:
                via[target] = here
                if not inside(target, SIMULATOR):
                    todo.append(target)
    return via


def test_robot_side_code_never_reaches_the_simulator():
    """Through any chain of imports: a robot-side module importing a scoring helper that imports
    the simulator reaches it as surely as one importing it."""
    for name in GRAPH:
        if inside(name, SIMULATOR) or name in SIMULATOR_USERS:
            continue
        via = reached_from(name)
        for target in sorted(t for t in via if inside(t, SIMULATOR)):
            chain = [target]
            while chain[-1] != name:
                chain.append(via[chain[-1]])
            raise AssertionError(
                f"{name} (robot-side) reaches the simulator: {' -> '.join(reversed(chain))}"
            )


def test_every_module_allowed_the_simulator_uses_it():
    """The allow-list holds no stale entry: each module on it reaches the simulator (itself, or
    as a command's package through the subcommand that does)."""
    for name in sorted(SIMULATOR_USERS):
        assert name in GRAPH, f"{name} is no module"
        assert any(inside(t, SIMULATOR) for t in reached_from(name)), (
            f"{name} no longer needs the simulator"
        )


WINGS = ("vision.serve", "vision.evaluation", "vision.cli")


def test_the_detection_core_imports_none_of_its_wings():
    core = [n for n in GRAPH if n.split(".")[0] == "vision" and not inside(n, WINGS)]
    assert "vision.pipeline" in core and "vision.goals" in core
    for name in core:
        wings = sorted(t for t in GRAPH[name] if inside(t, WINGS))
        assert not wings, f"{name} (the detection core) imports {', '.join(wings)}"


def test_the_architecture_page_lists_the_modules_allowed_the_simulator():
    page = (ROOT / "docs" / "architecture.md").read_text()
    sentence = page[page.index("Only these modules may reach the simulator") :]
    sentence = sentence[: sentence.index("Tests, benchmarks")]
    assert set(re.findall(r"`([\w.]+)`", sentence)) == SIMULATOR_USERS


def test_hal_finds_the_simulator_through_entry_points_only():
    # hal opens sim:// and emulate=1 by entry point (hal.uri); its __init__ names no module of
    # the simulator, not even as a string.
    text = (ROOT / "hal" / "__init__.py").read_text()
    assert "hal.sim" not in text.replace("(``hal.sim``)", "")
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert 'sim = "hal.sim:CAMERA_SCHEME"' in pyproject
    assert 'nao = "hal.emulated.devices:emulated_nao_kernel"' in pyproject


def test_the_world_does_not_import_the_devices():
    for name, targets in GRAPH.items():
        if inside(name, ("hal.sim",)):
            reached = sorted(t for t in targets if inside(t, ("hal.emulated",)))
            assert not reached, f"{name} imports the emulated devices: {', '.join(reached)}"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (as a path that returns to its start), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (cycle := visit(target)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def test_no_import_cycles():
    cycle = find_cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
