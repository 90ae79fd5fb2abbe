"""The house plan (STYLE.md) holds: the pure core imports nothing outward, importing pmk_net
loads no zenoh, pybullet or cv2, keys are built only in transport/keys.py, and `pmk --help`
lists every command with its purpose."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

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
