"""The house plan (STYLE.md) holds: the pure core imports nothing outward, importing pmk_net
loads no zenoh, pybullet or cv2, keys are built only in transport/keys.py, and `pmk --help`
lists every command with its purpose."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import pmk_net

ROOT = Path(pmk_net.__file__).parent
PURE = ("knowledge", "reasoning", "wire", "planning")
OUTWARD = ("zenoh", "pybullet", "pybullet_utils", "cv2", "pmk_net.transport", "pmk_net.sim",
           "pmk_net.recording", "pmk_net.agent", "pmk_net.perception")
OWNERS = {"zenoh": "transport", "pybullet": "sim", "pybullet_utils": "sim", "cv2": "perception"}


def imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


def modules_under(folder: str):
    return sorted((ROOT / folder).rglob("*.py"))


def test_the_pure_core_imports_nothing_outward():
    bad = []
    for folder in PURE:
        for path in modules_under(folder):
            for name in imports(path):
                if any(name == o or name.startswith(o + ".") for o in OUTWARD):
                    bad.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not bad, "\n".join(bad)


def test_zenoh_pybullet_and_cv2_are_each_imported_in_one_folder_only():
    bad = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        for name in imports(path):
            top = name.split(".")[0]
            if top in OWNERS and rel.parts[0] != OWNERS[top]:
                bad.append(f"{rel} imports {name} (only pmk_net/{OWNERS[top]} may)")
    assert not bad, "\n".join(bad)


def test_key_expressions_are_built_only_in_keys_py():
    pattern = re.compile(r"""f?["']pmk(sim)?/""")
    bad = [f"{p.relative_to(ROOT)}:{i}" for p in ROOT.rglob("*.py") if p.name != "keys.py"
           for i, line in enumerate(p.read_text().splitlines(), 1)
           if pattern.search(line) and not line.lstrip().startswith("#")]
    assert not bad, "keys built outside transport/keys.py: " + ", ".join(bad)


def test_importing_pmk_net_loads_no_middleware_simulator_or_opencv():
    code = ("import sys, pmk_net, pmk_net.knowledge, pmk_net.wire, pmk_net.vocab, pmk_net.cli; "
            "print(sorted(m for m in ('zenoh', 'pybullet', 'cv2') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_public_api():
    assert sorted(pmk_net.__all__) == ["IOC", "PMK", "PROTOCOL_VERSION", "PmkError", "__version__"]


def test_pmk_help_lists_every_command_with_a_purpose():
    from pmk_net.cli import COMMANDS
    out = subprocess.run([sys.executable, "-m", "pmk_net.cli", "--help"], capture_output=True, text=True, check=True)
    for name, (_, _, purpose) in COMMANDS.items():
        line = next((l for l in out.stdout.splitlines() if l.strip().startswith(name + " ")), None)
        assert line is not None, f"{name} missing from pmk --help"
        assert purpose.split()[0] in line


REPO = ROOT.parent
MAX_LINES = 450


def _private_imports(path: Path) -> list[str]:
    """``from M import _name`` where M is another module of ours (a seam used as a back door)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("pmk_net"):
            bad += [f"{node.module}.{a.name}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")]
    return bad


def test_no_module_imports_another_modules_private_names():
    bad = [f"{p.relative_to(REPO)} imports {name}" for p in
           sorted([*ROOT.rglob("*.py"), *(REPO / "agents").rglob("*.py")])
           for name in _private_imports(p)]
    assert not bad, "\n".join(bad)


def test_nothing_in_pmk_net_imports_the_robot_folders_upward():
    """The robots' own folders (agents/ at the repository's top, pmk_net.agents installed) are
    reached only through the pmk_net.robots entry points, never imported by the package."""
    bad = [f"{p.relative_to(ROOT)} imports {name}" for p in ROOT.rglob("*.py") for name in imports(p)
           if name.split(".")[0] == "agents" or name.startswith("pmk_net.agents")]
    assert not bad, "\n".join(bad)


def test_no_module_is_over_450_lines():
    long = [f"{p.relative_to(REPO)}: {n} lines" for p in
            sorted([*ROOT.rglob("*.py"), *(REPO / "agents").rglob("*.py")])
            if (n := len(p.read_text().splitlines())) > MAX_LINES]
    assert not long, f"split these by idea (at most {MAX_LINES} lines a module):\n" + "\n".join(long)


def test_robots_know_no_ground_truth_by_construction():
    """A robot agent imports nothing of the simulator (scene files hold the true positions) and
    never asks the world for its ground truth: it gets the catalogue from the world process."""
    bad = []
    for path in sorted([*(ROOT / "robot").rglob("*.py"), *(REPO / "agents").rglob("*.py")]):
        for name in imports(path):
            if name == "pmk_net.sim" or name.startswith("pmk_net.sim.") or name.split(".")[0] in OWNERS:
                bad.append(f"{path.relative_to(REPO)} imports {name}")
        text = path.read_text()
        bad += [f"{path.relative_to(REPO)} reads the ground truth" for word in ("ground_truth", '"truth"')
                if word in text]
    assert not bad, "\n".join(bad)


def test_the_robot_entry_points_name_each_robot_folder():
    from pmk_net.robot.registry import known_robots, robot_config

    folders = sorted(p.parent.name for p in (REPO / "agents").glob("*/config.py"))
    assert known_robots() == folders == ["tiago", "yumi"]
    assert all(robot_config(n).robot == n for n in folders)


def test_an_unknown_robot_is_refused_by_name():
    from pmk_net.errors import BadArguments
    from pmk_net.robot.registry import robot_config

    with pytest.raises(BadArguments, match=r"no robot 'r2d2' is installed \(known: tiago, yumi"):
        robot_config("r2d2")


@pytest.mark.slow
def test_the_wheel_installs_one_top_level_name(tmp_path):
    import shutil

    src = tmp_path / "src"  # a copy: setuptools writes build/ beside the sources it builds
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(".git", ".venv", "logs", "build", "*.egg-info",
                                                             "__pycache__", ".hypothesis", ".pytest_cache"))
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                          "-q", "-w", str(tmp_path), str(src)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    (wheel,) = tmp_path.glob("pmk_net-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"pmk_net", f"{wheel.name.split('-')[0]}-{wheel.name.split('-')[1]}.dist-info"}, tops
    for shipped in ("pmk_net/agents/yumi/config.py", "pmk_net/agents/tiago/config.py",
                    "pmk_net/robot/run.py", "pmk_net/ontology/pmk.ttl", "pmk_net/scenes/ioclab.toml"):
        assert shipped in names
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    with zipfile.ZipFile(wheel) as z:
        text = z.read(entry).decode()
    assert "[pmk_net.robots]" in text and "yumi = pmk_net.agents.yumi.config:CONFIG" in text


def _module_graph() -> dict[str, set[str]]:
    """Module -> the pmk_net modules it imports when it runs (at the top or inside a function;
    not under ``if TYPE_CHECKING:``, which never runs)."""
    mods = {}
    for p in ROOT.rglob("*.py"):
        name = ".".join(p.relative_to(ROOT.parent).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    graph = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        skip = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                and "TYPE_CHECKING" in ast.unparse(node.test) for n in ast.walk(node)}
        deps = set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                deps |= {f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in mods else node.module
                         for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names}
        graph[name] = {d for d in deps if d in mods and d != name}
    return graph


def test_no_import_cycle_runs():
    graph, cycles = _module_graph(), []
    for start in graph:  # a depth-first walk back to the start: small graph, plain search
        stack = [(start, [start])]
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    cycles.append(" -> ".join(path + [start]))
                elif nxt not in path and len(path) < 8:
                    stack.append((nxt, path + [nxt]))
    assert not cycles, "import cycles:\n" + "\n".join(sorted(set(cycles))[:20])


def test_only_cli_reads_argv_or_configures_logging():
    bad = []
    for path in ROOT.rglob("*.py"):
        if path == ROOT / "cli.py":
            continue
        text = path.read_text()
        for word in ("sys.argv", "basicConfig", '__name__ == "__main__"', "addHandler("):
            if word in text:
                bad.append(f"{path.relative_to(ROOT)}: {word}")
    assert not bad, "only pmk_net/cli.py reads argv or sets up logging (tools/ and bench/ may):\n" + "\n".join(bad)
