"""Generated layouts end to end (issue 12): `pmk scene random` writes a variation of a case
scene, `pmk demo` serves it with real processes (world, recorder, YuMi and TIAGo agents) on real
zenoh over 127.0.0.1, real rendering and OpenCV. The whole benchmark over 40 seeds is
`bench/competence.py` (docs/benchmarks.md); the suite runs these fixed seeds, chosen for what
they vary, and checks the account against the variation's own geometry."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pmk_net.sim.generate import generate

pytestmark = pytest.mark.slow
PMK = [sys.executable, "-m", "pmk_net.cli"]

#: seed, task, and what the seed varies (from its own notes, checked below): the box on the
#: YuMi's right, the drink 10 cm off its centre, a pickable blocker (picked, not pushed), the
#: servingTable moved. One seed: the suite's time budget (docs/benchmarks.md has the 40)
SEEDS = [(4, "serve-wine", "blocker cup01 (Cup) on ST1")]


@pytest.mark.parametrize("seed,task,varies", SEEDS)
def test_a_generated_variation_is_served(tmp_path, seed, task, varies):
    scene = tmp_path / "scene.toml"
    made = subprocess.run([*PMK, "scene", "random", "--seed", str(seed), "--task", task, "-o", str(scene)],
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    variation, _ = generate(seed, task)
    assert any(varies in n for n in variation.notes), variation.notes
    res = subprocess.run([*PMK, "demo", task, "--scene", str(scene), "--logs", str(tmp_path), "--timeout", "600"],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0 and "RESULT: SUCCESS" in res.stdout, res.stdout[-5000:] + res.stderr[-2000:]
    if variation.blocker and variation.blocker.startswith("cup"):
        assert f"pick {variation.blocker}" in res.stdout and f"push {variation.blocker}" not in res.stdout
