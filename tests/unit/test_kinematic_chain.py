"""The pure-numpy chain (sim/kinematics.Chain) read from the YuMi's URDF is pybullet's twin:
the same tool pose and Jacobian at any joint values, and its DLS reaches what random joint
values put the tool at."""

from __future__ import annotations

import numpy as np

from pmk_net.sim.kinematics import Chain, Kinematics
from pmk_net.sim.robots import YUMI_URDF


def test_chain_matches_the_pybullet_twin_and_solves():
    rng = np.random.default_rng(3)
    for side in ("right", "left"):
        chain = Chain(YUMI_URDF.read_text(), f"yumi_{side}_tcp")
        assert chain.joints == [f"yumi_{side}_joint_{k}" for k in range(1, 8)]
        kin = Kinematics(str(YUMI_URDF))
        try:
            joints = [kin.joint_index[n] for n in chain.joints]
            tcp = kin.link_index[f"yumi_{side}_tcp"]
            for _ in range(20):
                q = rng.uniform(chain.lo, chain.hi)
                full = {j: 0.0 for j in kin.movable} | dict(zip(joints, q))
                kin.set_joints(full)
                p, R = kin.link_pose(tcp)
                lin, ang = kin.jacobian(tcp, full)
                cols = [kin.movable.index(j) for j in joints]
                p2, R2, J2, A2 = chain.jacobian(q)
                assert np.allclose(p, p2, atol=1e-6) and np.allclose(R, R2, atol=1e-6)
                assert np.allclose(lin[:, cols], J2, atol=1e-6) and np.allclose(ang[:, cols], A2, atol=1e-6)
            solved = 0
            for _ in range(10):
                p, R = chain.fk(rng.uniform(chain.lo, chain.hi))
                solved += any(chain.solve(p, R, q0).ok for q0 in (np.zeros(7), rng.uniform(chain.lo, chain.hi)))
            assert solved >= 8
        finally:
            kin.close()
