"""The import graph of src/dual_arm_htn flows one way: the shared modules (config, rigid-body maths,
the WAM's description and kinematics, time profiles) -> sim, perception, htn -> executive -> viz ->
ros -> benchmark. No library imports ros or benchmark (nor the generated msg/srv modules, which are
ROS's edge); htn, perception and executive, and their nodes in ros/, never import sim (the
simulator is one implementation of the robot's interfaces, not something the planner knows).

Every import statement counts, at module level or inside a function. The few violations that remain
are listed in KNOWN_EXCEPTIONS with the part that removes them; the list may only shrink: an entry
that no longer occurs fails the test too, so that it is deleted with the import it excused.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "dual_arm_htn"

#: Rank of each part of the package: a module may import parts of its own rank or lower only.
RANK = {
    "__init__": 0,
    "config": 0,
    "transforms": 0,
    "wam": 0,
    "profiles": 0,
    "kinematics": 0,
    "sim": 1,
    "perception": 1,
    "htn": 1,
    "executive": 2,
    "viz": 3,
    "msg": 4,
    "srv": 4,
    "ros": 4,
    "benchmark": 5,
}
#: Parts that never import the simulator, whatever their rank.
NO_SIM = ("htn", "perception", "executive")
#: The ROS adapters of those parts never import it either (the simulator's own adapters in ros/ do).
NO_SIM_NODES = (
    "dual_arm_htn.ros.htn_planner_node",
    "dual_arm_htn.ros.perception_node",
    "dual_arm_htn.ros.executive_node",
    "dual_arm_htn.ros.geometry_client",
    "dual_arm_htn.ros.calls",
)
#: Within rank 0 the shared modules import each other only in this order (config first).
SHARED_ORDER = ("__init__", "config", "transforms", "wam", "profiles", "kinematics")

#: (importing module, imported part) -> who removes it. Shrinks to nothing.
KNOWN_EXCEPTIONS: dict = {}


def _part(module: str) -> str:
    """``dual_arm_htn.htn.domain`` -> ``htn``; ``dual_arm_htn.config`` -> ``config``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _module_of(path: Path, package: Path = PACKAGE) -> str:
    rel = path.relative_to(package.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts.pop()
    return ".".join(parts)


def imports_of(source: str, module: str, is_package: bool = False) -> set[str]:
    """Every ``dual_arm_htn.*`` module that the source of ``module`` imports (absolute or relative,
    anywhere in it)."""
    package = module if is_package else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(source, module)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                names = [".".join(base + ([node.module] if node.module else []))]
            else:
                names = [node.module or ""]
            # ``from dual_arm_htn import sim`` imports the part ``sim``.
            if names == ["dual_arm_htn"]:
                names = [f"dual_arm_htn.{a.name}" for a in node.names]
        else:
            continue
        out.update(n for n in names if n == "dual_arm_htn" or n.startswith("dual_arm_htn."))
    return out


def imports(path: Path, package: Path = PACKAGE) -> set[str]:
    """:func:`imports_of` a file of the package."""
    return imports_of(path.read_text(), _module_of(path, package), path.name == "__init__.py")


def violations(package: Path = PACKAGE) -> dict[tuple[str, str], str]:
    """(importing module, imported part) -> the rule it breaks."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        module = _module_of(path, package)
        src = _part(module)
        if src not in RANK:
            out[(module, src)] = f"part {src!r} has no rank: add it to RANK"
            continue
        for target in imports(path, package):
            dst = _part(target)
            if dst == src:
                continue
            if dst not in RANK:
                out[(module, dst)] = f"imports {target}, of a part with no rank"
            elif RANK[dst] > RANK[src]:
                out[(module, dst)] = f"imports {target}: rank {RANK[dst]} above its own {RANK[src]}"
            elif dst == "sim" and (src in NO_SIM or module in NO_SIM_NODES):
                out[(module, dst)] = f"imports {target}: {module} never imports the simulator"
            elif RANK[src] == 0 and SHARED_ORDER.index(dst) > SHARED_ORDER.index(src):
                out[(module, dst)] = f"imports {target}, later in the shared order {SHARED_ORDER}"
    return out


def test_imports_flow_one_way():
    found = violations()
    new = {k: why for k, why in found.items() if k not in KNOWN_EXCEPTIONS}
    assert not new, "\n".join(f"{m}: {why}" for (m, _), why in sorted(new.items()))


def test_known_exceptions_still_occur():
    """An exception whose import is gone is deleted from KNOWN_EXCEPTIONS."""
    gone = sorted(set(KNOWN_EXCEPTIONS) - set(violations()))
    assert not gone, f"remove from KNOWN_EXCEPTIONS: {gone}"


@pytest.mark.parametrize(
    "source, expected",
    [
        ("from dual_arm_htn.sim import world\n", {"dual_arm_htn.sim"}),
        ("def f():\n    from dual_arm_htn.ros.calls import Service\n", {"dual_arm_htn.ros.calls"}),
        ("import dual_arm_htn.benchmark.runs as r\n", {"dual_arm_htn.benchmark.runs"}),
        ("from dual_arm_htn import sim, config\n", {"dual_arm_htn.sim", "dual_arm_htn.config"}),
        ("from ..sim import world\n", {"dual_arm_htn.sim"}),
        ("import numpy\n", set()),
    ],
)
def test_the_checker_sees_every_form_of_import(source, expected):
    """The checker itself, on a module of htn/ with each form of import."""
    assert imports_of(source, "dual_arm_htn.htn.probe") == expected


def test_the_checker_flags_each_rule(tmp_path):
    """A made-up package breaking each rule once, beside imports that are fine."""
    pkg = tmp_path / "dual_arm_htn"
    files = {
        "config.py": "import numpy\n",
        "transforms.py": "from dual_arm_htn.config import ARMS\n",
        "wam.py": "from dual_arm_htn import kinematics\n",  # later in the shared order
        "htn/a.py": "from dual_arm_htn.perception.belief import Belief\n",
        "htn/b.py": "def f():\n    from dual_arm_htn.sim import world\n",  # never sim
        "perception/c.py": "from dual_arm_htn.ros.calls import Service\n",  # climbs to ros
        "executive/d.py": "from dual_arm_htn.htn import plan\n",
        "ros/perception_node.py": "from dual_arm_htn.sim import scenarios\n",  # node, never sim
        "ros/wam_driver_node.py": "from dual_arm_htn.sim import world\n",
        "benchmark/e.py": "from dual_arm_htn.ros import launching\n",
        "gui/f.py": "import os\n",  # a part with no rank
    }
    for name, text in files.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    assert sorted(violations(pkg)) == [
        ("dual_arm_htn.gui.f", "gui"),
        ("dual_arm_htn.htn.b", "sim"),
        ("dual_arm_htn.perception.c", "ros"),
        ("dual_arm_htn.ros.perception_node", "sim"),
        ("dual_arm_htn.wam", "kinematics"),
    ]


@pytest.mark.parametrize(
    "module",
    sorted(
        _module_of(p)
        for p in PACKAGE.rglob("*.py")
        if p.name != "__main__.py" and not p.name.startswith("_probe")
    ),
)
def test_every_module_imports(module):
    """Every module imports without a master (a moved name breaks here, not in a rostest)."""
    importlib.import_module(module)
