"""Inverse kinematics for reachability: Pinocchio (``pin``) against the project's own solver.

The project's solver (``pmk_net.sim.kinematics``) is damped least squares on pybullet's
Jacobian of a kinematic twin. Pinocchio is the field's rigid-body library (the team behind
example-robot-data). Both solve the same targets on the YuMi's right arm (``yumi.urdf``): poses
that random joint values within the limits put the tool at (reachable by construction), and
grasp poses on a grid over the mainTable (reachable or not, as they come). The same algorithm
runs on each (same damping, step clamp, iterations, starts), so what differs is the library's
forward kinematics and Jacobian: pybullet's twin, Pinocchio's ``computeFrameJacobian``, and
``pmk_net.sim.kinematics.Chain``, the same chain read from the URDF in pure numpy. Prints time per FK+Jacobian and per solve,
success on the reachable targets, and how often the two agree on the grid, as ratios against
the project's solver measured in the same process.

    .venv/bin/python bench/ik.py [--targets 200]      (with pip install -e '.[tools]')
    .venv/bin/python bench/ik.py --map 40             (the shipped map against the world)

``--map N`` instead checks the shipped reachability map (``ontology/yumi-reach.npz``, read as the
reasoning reads it) against the world's own grasp and place recipe on the pybullet twin
(``tests/reach_truth.py``) at N random points a kind over the tables in front of the YuMi, and
times one look-up against one decision of the world.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pmk_net.sim.kinematics import Chain, Kinematics, rotation_error  # noqa: E402

URDF = ROOT / "pmk_net" / "sim" / "assets" / "yumi.urdf"
JOINTS = [f"yumi_right_joint_{k}" for k in range(1, 8)]
TCP = "yumi_right_tcp"


class PinArm:
    """The same DLS as Kinematics._dls (first half damped 0.05, then 0.01; step clamped to
    0.4 rad), on Pinocchio's forward kinematics and frame Jacobian."""

    def __init__(self) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(URDF))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(TCP)
        self.idx = [self.model.joints[self.model.getJointId(n)].idx_q for n in JOINTS]
        self.vidx = [self.model.joints[self.model.getJointId(n)].idx_v for n in JOINTS]
        self.lo = self.model.lowerPositionLimit[self.idx]
        self.hi = self.model.upperPositionLimit[self.idx]
        self.q = pin.neutral(self.model)

    def fk_jac(self, qa: np.ndarray):
        pin = self.pin
        q = self.q.copy()
        q[self.idx] = qa
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame, pin.LOCAL_WORLD_ALIGNED)
        M = self.data.oMf[self.frame]
        return M.translation.copy(), M.rotation.copy(), J[:3, self.vidx], J[3:, self.vidx]

    def solve(self, target, R_target, q0, iters=150, tol_pos=1e-3, tol_rot=0.02):
        q = np.clip(np.array(q0, dtype=float), self.lo, self.hi)
        for it in range(1, iters + 1):
            lam2 = (0.01 if it > iters // 2 else 0.05) ** 2
            p, R, Jl, Ja = self.fk_jac(q)
            e_pos = target - p
            e_rot = rotation_error(R_target, R)
            if np.linalg.norm(e_pos) < tol_pos and np.linalg.norm(e_rot) < tol_rot:
                return True, q, it
            J = np.vstack([Jl, 0.3 * Ja])
            e = np.concatenate([e_pos, 0.3 * e_rot])
            step = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), e)
            q = np.clip(q + min(1.0, 0.4 / max(1e-9, float(np.max(np.abs(step))))) * step, self.lo, self.hi)
        return False, q, iters


def own_arm():
    kin = Kinematics(str(URDF))
    joints = [kin.joint_index[n] for n in JOINTS]
    return kin, joints, kin.link_index[TCP]


def starts(lo, hi, n, rng):
    return [np.zeros(len(lo))] + [rng.uniform(np.maximum(lo, -2.5), np.minimum(hi, 2.5)) for _ in range(n)]


def check_map(n: int, kinds: tuple[str, ...] = ("lateral", "top", "place")) -> None:
    from pmk_net.reasoning.reachmap import load_map
    from tests.reach_truth import base_point, world_reaches

    rng = np.random.default_rng(7)
    print(f"bench/ik.py --map — {platform.node()}, python {platform.python_version()}, {time.strftime('%Y-%m-%d')}")
    for kind in kinds:
        agree = reached = 0
        t_map = t_world = 0.0
        wrong = []
        for _ in range(n):
            side = str(rng.choice(["right", "left"]))
            p = (rng.uniform(-0.45, 0.45), rng.uniform(0.05, 0.65), 0.765 + rng.uniform(0.06, 0.22))
            m = load_map("yumi-reach.npz", side, kind)
            t0 = time.perf_counter()
            a = m.reaches(base_point(p))
            t_map += time.perf_counter() - t0
            t0 = time.perf_counter()
            b = world_reaches(side, kind, p)
            t_world += time.perf_counter() - t0
            agree += a == b
            reached += b
            if a != b:
                wrong.append(f"{side} {np.round(p, 3).tolist()} map {a} world {b}")
        print(f"{kind:8s} map and world agree on {agree}/{n} points (the world reaches {reached}); "
              f"look-up {t_map / n * 1e6:.0f} µs, world {t_world / n * 1e3:.0f} ms "
              f"(a look-up is 1/{t_world / max(t_map, 1e-9):.0f} of the world's decision)")
        for line in wrong:
            print(f"    disagree: {line}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--restarts", type=int, default=4)
    ap.add_argument("--map", type=int, default=0, help="Check the shipped map at this many points a kind.")
    ap.add_argument("--kinds", default="lateral,top,place", help="With --map: which ways of handling.")
    args = ap.parse_args()
    if args.map:
        check_map(args.map, tuple(args.kinds.split(",")))
        return
    rng = np.random.default_rng(1)
    kin, joints, tcp = own_arm()
    pa = PinArm()
    lo, hi = pa.lo, pa.hi
    print(f"bench/ik.py — {platform.node()}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, pinocchio {pa.pin.__version__}, {time.strftime('%Y-%m-%d')}")
    # forward kinematics + Jacobian agree?
    qs = [rng.uniform(lo, hi) for _ in range(200)]
    worst = 0.0
    for qa in qs:
        kin.set_joints(dict(zip(joints, qa)))
        p1, R1 = kin.link_pose(tcp)
        p2, R2, _, _ = pa.fk_jac(qa)
        worst = max(worst, float(np.linalg.norm(p1 - p2)), float(np.linalg.norm(R1 - R2)))
    chain = Chain(URDF.read_text(), TCP)
    assert chain.joints == JOINTS, chain.joints
    worst_np = max(max(float(np.linalg.norm(a - b)), float(np.linalg.norm(c - d)))
                   for qa in qs for (a, c, _, _), (b, d, _, _) in [(pa.fk_jac(qa), chain.jacobian(qa))])
    worst_j = max(float(np.abs(np.vstack(pa.fk_jac(qa)[2:]) - np.vstack(chain.jacobian(qa)[2:])).max()) for qa in qs)
    print(f"FK agreement over 200 random configurations: pybullet vs pinocchio worst {worst:.2e}, "
          f"numpy chain vs pinocchio {worst_np:.2e} (m / Frobenius), Jacobians {worst_j:.2e}")
    t0 = time.perf_counter()
    for qa in qs:
        q = dict(zip(joints, qa))
        kin.set_joints(q)
        kin.link_pose(tcp)
        kin.jacobian(tcp, {j: q.get(j, 0.0) for j in kin.movable})
    own_fk = (time.perf_counter() - t0) / len(qs)
    t0 = time.perf_counter()
    for qa in qs:
        pa.fk_jac(qa)
    pin_fk = (time.perf_counter() - t0) / len(qs)
    t0 = time.perf_counter()
    for qa in qs:
        chain.jacobian(qa)
    np_fk = (time.perf_counter() - t0) / len(qs)
    print(f"FK + Jacobian: own (pybullet twin) {own_fk * 1e6:.0f} µs, pinocchio {pin_fk * 1e6:.0f} µs "
          f"({pin_fk / own_fk:.2f}× own), numpy chain {np_fk * 1e6:.0f} µs ({np_fk / own_fk:.2f}× own)")
    # reachable targets: the tool pose of random joint values
    targets = []
    for _ in range(args.targets):
        qa = rng.uniform(lo, hi)
        p, R, _, _ = pa.fk_jac(qa)
        targets.append((p, R))
    rows = {}
    for name in ("own", "pinocchio", "numpy"):
        ok = its = 0
        t0 = time.perf_counter()
        for k, (p, R) in enumerate(targets):
            if name == "own":
                res = kin.solve(tcp, joints, p, R, {j: 0.0 for j in kin.movable}, restarts=args.restarts, seed=k)
                ok += res.ok
                its += res.iterations
            else:
                srng = np.random.default_rng(k)
                for q0 in starts(lo, hi, args.restarts, srng):
                    if name == "numpy":
                        r = chain.solve(p, R, q0)
                        good, n = r.ok, r.iterations
                    else:
                        good, _, n = pa.solve(p, R, q0)
                    its += n
                    if good:
                        ok += 1
                        break
        rows[name] = (ok, (time.perf_counter() - t0) / len(targets))
    base = rows["own"][1]
    for name, (ok, per) in rows.items():
        print(f"{name:10s} reachable targets solved {ok}/{len(targets)}, {per * 1e3:.1f} ms a target "
              f"({per / base:.2f}× own)")
    # grasp poses over the table: lateral, from the shoulder, level (the world's first frame)
    kin.set_joints({j: 0.0 for j in kin.movable})
    shoulder = kin.link_pose(joints[1])[0]
    agree = n = reach_own = reach_pin = reach_np = agree_np = 0
    t_own = t_pin = t_np = 0.0
    for x in np.arange(-0.5, 0.51, 0.1):
        for y in np.arange(0.05, 0.66, 0.1):
            g = np.array([y, -x, 0.085])  # base frame: x forward (the world's y), y left (-world x)
            d = g - shoulder
            d[2] = 0.0
            d /= np.linalg.norm(d)
            R = np.column_stack([d, np.cross([0, 0, 1], d), np.cross(d, np.cross([0, 0, 1], d))])
            t0 = time.perf_counter()
            a = kin.solve(tcp, joints, g, R, {j: 0.0 for j in kin.movable}, restarts=args.restarts).ok
            t_own += time.perf_counter() - t0
            t0 = time.perf_counter()
            b = any(pa.solve(g, R, q0)[0] for q0 in starts(lo, hi, args.restarts, np.random.default_rng(0)))
            t_pin += time.perf_counter() - t0
            t0 = time.perf_counter()
            c = any(chain.solve(g, R, q0).ok for q0 in starts(lo, hi, args.restarts, np.random.default_rng(0)))
            t_np += time.perf_counter() - t0
            agree += a == b
            agree_np += a == c
            reach_own += a
            reach_pin += b
            reach_np += c
            n += 1
    print(f"grid of {n} level lateral grasps 0.085 m above the table: own reaches {reach_own}, pinocchio "
          f"{reach_pin}, same verdict on {agree}/{n}; {t_own / n * 1e3:.1f} vs {t_pin / n * 1e3:.1f} ms a "
          f"point ({t_pin / t_own:.2f}× own); numpy chain reaches {reach_np}, same verdict as own on "
          f"{agree_np}/{n}, {t_np / n * 1e3:.1f} ms a point ({t_np / t_own:.2f}× own)")
    kin.close()


if __name__ == "__main__":
    main()
