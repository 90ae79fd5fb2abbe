"""Write the YuMi's reachability map (ontology/yumi-reach.npz) by sampled IK: for each point of a
grid in the robot's base frame, whether the world's own recipe finds a lateral grasp, a top
grasp, or a place pose there for the right arm (the left arm's is its mirror image). The
reasoning reads the map (robot-reachability-grasping and -placement); a test checks it against
the world's own solver. See pmk_net/sim/reachmap.py.

    python tools/make_reach.py [--kinds lateral,top,place] [--out ontology/yumi-reach.npz]

With Pinocchio installed (pip install 'pmk_net[tools]') it takes about 40 minutes with --jobs 2
on the 2-core machine; without it, pure numpy does the same about 3x slower.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from pathlib import Path

import numpy as np

from pmk_net.sim.reachmap import GRID, HOPELESS, KINDS, ArmSolver, sample, write_map

ROOT = Path(__file__).resolve().parents[1]


def _level(job: tuple[str, str, int]) -> tuple[str, int, object, float]:
    kind, backend, k = job
    solver = ArmSolver("right", backend)
    solver.hopeless = HOPELESS
    t0 = time.monotonic()
    return kind, k, sample(solver, kind, GRID, levels=[k])[:, :, k], time.monotonic() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--out", default=str(ROOT / "ontology" / "yumi-reach.npz"))
    ap.add_argument("--backend", choices=("auto", "pin", "numpy"), default="auto")
    ap.add_argument("--jobs", type=int, default=1, help="Processes (the machine has 2 cores, shared).")
    ap.add_argument("--keep", default=None, help="A map file whose other kinds are kept as they are.")
    args = ap.parse_args()
    kinds = args.kinds.split(",")
    backend = ArmSolver("right", args.backend).backend
    maps = {kind: np.zeros(GRID.shape, dtype=bool) for kind in kinds}
    if args.keep:
        with np.load(args.keep) as old:
            for key in old.files:
                side, _, kind = key.partition("/")
                if side == "right" and kind not in kinds:
                    maps[kind] = np.unpackbits(old[key])[: int(np.prod(GRID.shape))].astype(bool).reshape(GRID.shape)
    jobs = [(kind, args.backend, k) for kind in kinds for k in range(GRID.shape[2])]
    t0 = time.monotonic()
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        for kind, k, level, secs in pool.imap_unordered(_level, jobs):
            maps[kind][:, :, k] = level
            print(f"  {kind} z = {GRID.origin[2] + GRID.step[2] * k:.2f}: {int(level.sum())} points reached "
                  f"({secs:.0f} s; {time.monotonic() - t0:.0f} s in all)", flush=True)
    for kind in maps:
        print(f"{kind}: {int(maps[kind].sum())} of {maps[kind].size} points reached ({backend})")
    print(f"wrote {write_map(args.out, maps, GRID, backend=backend)}")


if __name__ == "__main__":
    main()
