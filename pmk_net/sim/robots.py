"""The robots of the simulated lab: a YuMi of our own and PAL's TIAGo, joints looked up by name.

Each robot is loaded into the world's client and, as a kinematic twin, into its own DIRECT
client for inverse kinematics (``pmk_net.sim.kinematics``). Motion is position control, stepped
by the world. What a model has (a hand that closes or presses, a base that drives, a head or a
wrist that looks) is data, a :class:`RobotModel` looked up once by the scene's class; the actions
choose by its fields, never by the robot's name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pybullet

from pmk_net.errors import BadArguments, SimulationError
from pmk_net.geometry import matrix_to_quat, quat_to_matrix, rotation_z
from pmk_net.sim.kinematics import IKResult, Kinematics
from pmk_net.sim.scene import SceneRobot

__all__ = ["Arm", "YUMI_HOME", "Robot", "RobotModel", "MODELS", "PARALLEL", "FINGER_WALL", "YUMI_URDF", "tiago_urdf",
           "make_robot", "CameraMount"]

YUMI_URDF = Path(__file__).resolve().parent / "assets" / "yumi.urdf"


def tiago_share() -> Path:
    """``cmeel.prefix/share`` of the installed ``example-robot-data`` (meshes resolve from it)."""
    import sysconfig

    for key in ("purelib", "platlib"):
        share = Path(sysconfig.get_paths()[key]) / "cmeel.prefix" / "share"
        if (share / "example-robot-data").is_dir():
            return share
    raise SimulationError("the TIAGo model needs the example-robot-data package "
                          "(pip install example-robot-data==6.0.0)")


#: the hand's joints that stay movable: the first knuckle of each finger curls it
TIAGO_FINGERS = ("hand_thumb_flex_1_joint", "hand_index_flex_1_joint", "hand_middle_flex_1_joint",
                 "hand_ring_flex_1_joint", "hand_little_flex_1_joint")


def tiago_urdf() -> Path:
    """PAL's TIAGo from example-robot-data, with the Hey5 hand's mimic chains frozen.

    The hand has 38 revolute joints (mimic and virtual ones pybullet cannot couple); with all of
    them the world stepped 10-20x slower (measured). The derived file freezes every hand joint but
    the first knuckle of each finger, freezes the wheels (the base moves kinematically) and
    drops the collision of MoveIt's ``hand_safety_box``. Written once next to the temp dir.
    """
    import hashlib
    import re
    import tempfile

    src = tiago_share() / "example-robot-data" / "robots" / "tiago_description" / "robots" / "tiago.urdf"
    # the copy lives elsewhere, so its package:// meshes are made absolute
    text = src.read_text(encoding="utf-8").replace("package://example-robot-data/",
                                                   f"{tiago_share() / 'example-robot-data'}/")

    def freeze(m: re.Match[str]) -> str:
        name = m.group(1)
        keep = name in TIAGO_FINGERS or not (name.startswith("hand_") or name.startswith("wheel_"))
        return m.group(0) if keep else f'<joint name="{name}" type="fixed"'

    text = re.sub(r'<joint name="([^"]+)" type="(?:revolute|continuous)"', freeze, text)
    text = re.sub(r'(<link name="hand_safety_box">.*?)<collision>.*?</collision>', r"\1", text, flags=re.S)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    # not "pmk_net": a folder of that name in the temp dir shadows the package for a Python started there
    out = Path(tempfile.gettempdir()) / "pmk-net-assets" / f"tiago-{digest}.urdf"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(f".{id(text)}.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(out)  # atomic: several world processes may start at once
    return out


@dataclass(frozen=True)
class CameraMount:
    """A camera on a robot link: ``camera2link`` is the OpenCV optical frame in the link frame."""

    id: str
    link: str
    camera2link: tuple[tuple[float, ...], ...]
    width: int
    height: int
    fov: float
    near: float
    far: float


@dataclass
class Arm:
    name: str
    joints: list[int]
    tcp: int
    fingers: list[int]
    finger_links: list[int]
    finger_open: list[float]
    finger_closed: list[float]
    home: list[float]
    payload: float
    #: the link whose height the IK's redundancy raises
    elbow: int | None = None
    #: a fixed constraint holding an attached object: (constraint id, body)
    held: tuple[int, int] | None = None
    #: per-action fault injection: the next grasp slips
    slip: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


class Robot:
    """One robot body in the world, its arms, cameras and kinematic twin."""

    def __init__(self, client: Any, spec: SceneRobot, model: "RobotModel", urdf: Path, *,
                 search_path: str | None = None, flags: int = 0) -> None:
        self.client, self.spec, self.id, self.cls, self.model = client, spec, spec.id, spec.cls, model
        if search_path:
            client.setAdditionalSearchPath(search_path)
        self.base_z = spec.position[2]
        orn = matrix_to_quat(rotation_z(spec.yaw)).tolist()
        self.body = client.loadURDF(str(urdf), list(spec.position), orn, useFixedBase=True, flags=flags)
        self.kin = Kinematics(str(urdf), flags=flags, search_path=search_path)
        self.kin.set_base(spec.position, orn)
        self.joint: dict[str, int] = {}
        self.link: dict[str, int] = {}
        for j in range(client.getNumJoints(self.body)):
            info = client.getJointInfo(self.body, j)
            self.joint[info[1].decode()] = j
            self.link[info[12].decode()] = j
        self.arms: dict[str, Arm] = {}
        self.cameras: dict[str, CameraMount] = {}

    # -- names -------------------------------------------------------------------------------
    def j(self, name: str) -> int:
        try:
            return self.joint[name]
        except KeyError:
            raise SimulationError(f"robot {self.id}: no joint {name!r}") from None

    def l(self, name: str) -> int:  # noqa: E743 - "link", kept short beside j()
        try:
            return self.link[name]
        except KeyError:
            raise SimulationError(f"robot {self.id}: no link {name!r}") from None

    def arm(self, name: str | None) -> Arm:
        if name is None and len(self.arms) == 1:
            return next(iter(self.arms.values()))
        if name not in self.arms:
            raise BadArguments(f"robot {self.id} has no arm {name!r} (arms: {', '.join(self.arms)})")
        return self.arms[name]

    # -- state -------------------------------------------------------------------------------
    def q(self) -> dict[int, float]:
        c = self.client
        return {j: c.getJointState(self.body, j)[0] for j in self.kin.movable}

    def base_pose(self) -> tuple[list[float], list[float]]:
        """pybullet's base pose: that of the base link's centre of mass (what the twin mirrors)."""
        pos, orn = self.client.getBasePositionAndOrientation(self.body)
        return list(pos), list(orn)

    def base_frame(self) -> tuple[list[float], float]:
        """The base link's own frame (on the floor for TIAGo): position and yaw."""
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.body)
        lpos, lorn = c.getDynamicsInfo(self.body, -1)[3:5]
        ipos, iorn = c.invertTransform(lpos, lorn)
        fpos, forn = c.multiplyTransforms(pos, orn, ipos, iorn)
        return list(fpos), float(c.getEulerFromQuaternion(forn)[2])

    def set_base_frame(self, x: float, y: float, yaw: float) -> None:
        """Put the base link's frame at (x, y, its height) with heading ``yaw``."""
        c = self.client
        lpos, lorn = c.getDynamicsInfo(self.body, -1)[3:5]
        pos, orn = c.multiplyTransforms([x, y, self.base_z], c.getQuaternionFromEuler([0, 0, yaw]), lpos, lorn)
        c.resetBasePositionAndOrientation(self.body, pos, orn)

    def tcp_pose(self, arm: Arm) -> tuple[np.ndarray, np.ndarray]:
        s = self.client.getLinkState(self.body, arm.tcp, computeForwardKinematics=True)
        return np.array(s[4]), quat_to_matrix(s[5])

    def reset(self, q: dict[int, float]) -> None:
        for j, v in q.items():
            self.client.resetJointState(self.body, j, v)
        self.hold_all()

    def hold_all(self) -> None:
        """Command every movable joint to stay where it is (position control)."""
        q = self.q()
        joints = list(q)
        self.client.setJointMotorControlArray(self.body, joints, pybullet.POSITION_CONTROL,
                                              targetPositions=[q[j] for j in joints],
                                              forces=[self._force(j) for j in joints])

    def _force(self, j: int) -> float:
        info = self.client.getJointInfo(self.body, j)
        return float(info[10]) if info[10] > 0 else 100.0

    # -- kinematics --------------------------------------------------------------------------
    def kin_solve(self, arm: Arm, position: Sequence[float], rotation: np.ndarray | None, *,
                  restarts: int = 4, link: int | None = None, iters: int = 150, seed: int = 0) -> IKResult:
        """Limit-respecting IK for ``arm``'s tool (or ``link``) from the robot's current joints."""
        pos, orn = self.base_pose()
        self.kin.set_base(pos, orn)
        return self.kin.solve(arm.tcp if link is None else link, arm.joints, position, rotation, self.q(),
                              restarts=restarts, elbow=arm.elbow, iters=iters, seed=seed)

    def command(self, joints: Sequence[int], targets: Sequence[float], *, force_scale: float = 1.0,
                max_velocity: float | None = None) -> None:
        kw = {}
        if max_velocity is not None:
            for j, t in zip(joints, targets):
                self.client.setJointMotorControl2(self.body, j, pybullet.POSITION_CONTROL, targetPosition=t,
                                                  force=self._force(j) * force_scale, maxVelocity=max_velocity)
            return
        self.client.setJointMotorControlArray(self.body, list(joints), pybullet.POSITION_CONTROL,
                                              targetPositions=list(targets),
                                              forces=[self._force(j) * force_scale for j in joints], **kw)

    def tracking_error(self, joints: Sequence[int], targets: Sequence[float]) -> float:
        return max(abs(self.client.getJointState(self.body, j)[0] - t) for j, t in zip(joints, targets))


#: the YuMi's arms at rest: tools beside the body, pointing forward-down, clear of the fixed
#: camera's view of the table (the left arm the mirror of the right: joints about x and z negated)
YUMI_HOME = {"right": (-1.009, -0.777, 2.169, -2.002, -1.737, 2.059, 0.134),
             "left": (1.009, -0.777, -2.169, -2.002, 1.737, 2.059, -0.134)}


def _yumi(client: Any, spec: SceneRobot, model: "RobotModel") -> Robot:
    r = Robot(client, spec, model, YUMI_URDF)
    home = YUMI_HOME
    for side in ("right", "left"):
        p = f"yumi_{side}"
        fingers = [r.j(f"{p}_finger_l_joint"), r.j(f"{p}_finger_r_joint")]
        r.arms[side] = Arm(name=side, joints=[r.j(f"{p}_joint_{k}") for k in range(1, 8)],
                           tcp=r.l(f"{p}_tcp"), fingers=fingers,
                           finger_links=[r.l(f"{p}_finger_l"), r.l(f"{p}_finger_r")],
                           finger_open=[0.025, 0.025], finger_closed=[0.0, 0.0], home=list(home[side]), payload=0.5,
                           elbow=r.l(f"{p}_link_4"))
    cam2link = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    r.cameras["yumi-wrist-camera"] = CameraMount(id="yumi-wrist-camera", link="yumi_left_camera",
                                                 camera2link=cam2link, width=320, height=240, fov=60.0,
                                                 near=0.1, far=1.5)
    _go_home(r)
    return r


def _tiago(client: Any, spec: SceneRobot, model: "RobotModel") -> Robot:
    share = tiago_share()
    r = Robot(client, spec, model, tiago_urdf(), search_path=str(share))
    hand_j = [r.j(n) for n in TIAGO_FINGERS]
    closed = [r.kin.limits[j][1] for j in hand_j]
    finger_links = [r.link[n] for n in r.link if n.startswith("hand_") and n not in ("hand_grasping_frame", "hand_safety_box")]
    # the torso stays lifted: the tucked arm then rides above table height, and unfolding it
    # beside a table sweeps nothing (seen: at mid height it swept through the servingTable)
    arm_j = [r.j(f"arm_{k}_joint") for k in range(1, 8)]
    r.arms["arm"] = Arm(name="arm", joints=arm_j, tcp=r.l("hand_grasping_frame"), fingers=hand_j,
                        finger_links=finger_links, finger_open=[0.0] * len(hand_j), finger_closed=closed,
                        home=[0.05, -0.573, -0.971, 2.037, -0.768, 1.414, 0.079], payload=3.0,
                        elbow=r.l("arm_4_link"))
    r.arms["arm"].extra["torso"] = (r.j("torso_lift_joint"), r.kin.limits[r.j("torso_lift_joint")][1])
    # the links are thick meshes around their axes, the fingers reach past the grasping frame
    r.arms["arm"].extra.update(radius=0.08, tip=0.06, spare_furniture=bool(model.spare_furniture))
    r.arms["arm"].extra["head"] = [r.j("head_1_joint"), r.j("head_2_joint")]
    # the links that form the finger wall (what a grasp presses on the object); the thumb and
    # the palm stand off it, 7-13 cm to the side: they must keep clear of the object (a cup's
    # handle on the thumb's side was hit and the cup thrown, seen: sim/grasping.hand_clear)
    r.arms["arm"].extra["wall_links"] = [r.link[n] for n in r.link
                                         if n.startswith(("hand_index", "hand_middle", "hand_ring", "hand_little"))]
    opt = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    r.cameras["tiago-head-camera"] = CameraMount(id="tiago-head-camera", link="xtion_rgb_optical_frame",
                                                 camera2link=opt, width=640, height=480, fov=49.5,
                                                 near=0.1, far=5.0)
    _go_home(r)
    return r


def _go_home(r: Robot) -> None:
    q = r.q()
    for arm in r.arms.values():
        if "torso" in arm.extra:
            q[arm.extra["torso"][0]] = arm.extra["torso"][1]
        q.update(dict(zip(arm.joints, arm.home)))
        q.update(dict(zip(arm.fingers, arm.finger_open)))
    r.reset(q)
    r.kin.set_joints(q)


#: the hands: two fingers that close on the object (the YuMi's), or the wall the fingers form,
#: pressed against the object's side with the knuckles left open (TIAGo's Hey5: a palm pocket
#: for a lateral grasp, a claw down beside the rim for a top one; ``pmk_net.sim.grasping``)
PARALLEL, FINGER_WALL = "parallel", "finger-wall"


@dataclass(frozen=True, kw_only=True)
class RobotModel:
    """What a robot model has, as the world's actions need it (the scene names it by ``cls``)."""

    cls: str
    #: loads the model into a client: its arms, cameras and home pose
    build: Callable[[Any, SceneRobot, "RobotModel"], Robot]
    #: PARALLEL or FINGER_WALL
    hand: str
    #: how many of a hand's links must touch an object for it to be held (both parallel fingers)
    grip_contacts: int
    #: a base that drives (``drive``: turn, straight, turn)
    mobile: bool = False
    #: the arm whose wrist carries the camera a ``look`` points; None: a pan/tilt head does
    look_arm: str | None = None
    #: one arm places and another takes it from there (``handover``)
    hands_over: bool = False
    #: link-name prefixes that pass through fixed furniture (a simplification, docs/architecture.md)
    spare_furniture: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.hand not in (PARALLEL, FINGER_WALL):
            raise SimulationError(f"robot model {self.cls}: hand {self.hand!r} (expected {PARALLEL!r} or "
                                  f"{FINGER_WALL!r})")


MODELS: dict[str, RobotModel] = {m.cls: m for m in (
    RobotModel(cls="YuMi", build=_yumi, hand=PARALLEL, grip_contacts=2, look_arm="left", hands_over=True),
    RobotModel(cls="TIAGo", build=_tiago, hand=FINGER_WALL, grip_contacts=1, mobile=True,
               spare_furniture=("arm_", "torso_", "wrist_")),
)}


def make_robot(client: Any, spec: SceneRobot) -> Robot:
    model = MODELS.get(spec.cls)
    if model is None:
        raise SimulationError(f"no robot model for class {spec.cls!r} (known: {', '.join(MODELS)})")
    return model.build(client, spec, model)
