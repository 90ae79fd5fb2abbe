"""`pmk scene check` names what is wrong in a scene file; `pmk scene pictures` writes each
camera's frame and a top view, and prints the relations perceived (the case study's own)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pmk_net.scenes import __file__ as scenes_init

SCENES = Path(scenes_init).parent
PMK = [sys.executable, "-m", "pmk_net.cli"]


def test_check_accepts_the_shipped_scenes_and_names_the_error_of_a_bad_one(tmp_path):
    ok = subprocess.run([*PMK, "scene", "check", str(SCENES / "ioclab.toml")], capture_output=True, text=True)
    assert ok.returncode == 0 and "✓" in ok.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENES / "ioclab.toml").read_text().replace('class = "Can"', 'class = "Teapot"'))
    out = subprocess.run([*PMK, "scene", "check", str(bad)], capture_output=True, text=True)
    assert out.returncode == 1
    assert "bad.toml" in out.stderr and "Teapot" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.slow
def test_pictures_of_the_case_study_scene(tmp_path):
    out = subprocess.run([*PMK, "scene", "pictures", str(SCENES / "ioclab.toml"), "-o", str(tmp_path)],
                         capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    pngs = {p.name for p in tmp_path.glob("*.png")}
    assert "top-view.png" in pngs and "fixed-camera.png" in pngs
    assert all((tmp_path / p).stat().st_size > 1_000 for p in pngs)
    relations = set(re.findall(r"^\s+(\S+) (on|inside|left|right) (\S+)$", out.stdout, re.M))
    assert ("wineglass01", "inside", "box01") in relations
    assert ("can01", "on", "smallTable") in relations
