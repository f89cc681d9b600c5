"""No ground truth in the loop: the code of the executive, htn_planner and perception calls no
simulation service (sim/...) and imports no simulation-only interface; the executive's gripper
client reads nothing of a release but whether the fingers stalled."""

import ast
import re
from pathlib import Path

PKG = Path(__file__).resolve().parents[2] / "src" / "dual_arm_htn"
#: The code of the three nodes: their libraries and their ROS adapters.
FILES = sorted(
    [p for part in ("executive", "htn", "perception") for p in (PKG / part).rglob("*.py")]
    + [
        PKG / "ros" / name
        for name in (
            "executive_node.py",
            "executive_clients.py",
            "htn_planner_node.py",
            "perception_node.py",
            "geometry_client.py",
            "calls.py",
            "kit.py",
        )
    ]
)
#: A service or topic name under sim/ in a string literal.
SIM_NAME = re.compile(r"""["']/?sim/""")
#: The simulator's own interfaces (its ground truth and its reset), and where they live.
SIM_ONLY = {"WorldState", "ResetSim", "PieceState"}
SIM_MODULES = ("dual_arm_htn.srv", "dual_arm_htn.msg")


def test_the_files_are_there():
    assert len(FILES) > 20 and all(p.exists() for p in FILES)


def test_no_simulation_service_is_called():
    hits = [
        f"{p.relative_to(PKG)}:{i}: {line.strip()}"
        for p in FILES
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if SIM_NAME.search(line)
    ]
    assert not hits, "\n".join(hits)


def test_no_simulation_only_interface_is_imported():
    hits = []
    for p in FILES:
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module in SIM_MODULES:
                hits += [
                    f"{p.relative_to(PKG)}:{node.lineno}: {a.name}"
                    for a in node.names
                    if a.name in SIM_ONLY
                ]
    assert not hits, "\n".join(hits)
