"""The robots' own state in the Foxglove view, from asserted facts on generated layouts: each
arm's tool point and each camera is a frame that reaches the world, at its timestamp, at the
pose the facts state (computed here from the facts' numbers, not by pmk_net); a base that moves
keeps the stated world poses; the plan's steps are Log entries with their outcomes; malformed
state is named and changes nothing else. And pmk_net.robot.stating on an executor stand-in: what
a step states, that an unmoved arm is not restated, that stating never fails a step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rdflib import Literal, URIRef

from pmk_net.errors import PmkError
from pmk_net.planning.model import Step
from pmk_net.recording.foxglove import export
from pmk_net.recording.load import Recording
from pmk_net.robot import stating
from pmk_net.vocab import IOC, PMK, individual
from tests.foxglove_read import ns, read_export
from tests.view_layouts import random_layout, robot_facts, write_run

ARM, GRIPPER, HEAD, FIXED = IOC.TIAGo_Arm, IOC.TIAGo_Gripper, IOC.TIAGo_HeadCamera, IOC.FixedCamera


def _rotation(q) -> np.ndarray:
    """The rotation of a unit quaternion (x, y, z, w), the textbook formula."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _random_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = rng.normal(size=4)
    return _rotation(q / np.linalg.norm(q)), rng.uniform(-1.5, 1.5, 3) + [0, 0, 1.0]


def _eye_facts(cam, R: np.ndarray, p: np.ndarray) -> list:
    values = [*p, *R[:, 2], *R[:, 0]]  # optical centre, optical axis, image x axis
    props = (PMK.eyeX, PMK.eyeY, PMK.eyeZ, PMK.viewX, PMK.viewY, PMK.viewZ,
             PMK.imageRightX, PMK.imageRightY, PMK.imageRightZ)
    return [(URIRef(cam), q, Literal(float(v))) for q, v in zip(props, values)]


def _world_pose(fx, frame: str, at: int) -> np.ndarray:
    """The frame's pose in the world through the export's transforms at ``at``."""
    T = np.eye(4)
    while frame != "world":
        _, parent, _, tf = max((x for x in fx.tf if x[2] == frame and x[0] <= at), key=lambda x: x[0])
        r, t = tf.rotation, tf.translation
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = _rotation([r.x, r.y, r.z, r.w]), [t.x, t.y, t.z]
        T = step @ T
        frame = parent
    return T


def _stamp(fx, child: str) -> int:
    return max(x[0] for x in fx.tf if x[2] == child)


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_arms_and_cameras_are_frames_at_the_poses_their_facts_state(tmp_path, seed):
    rng = np.random.default_rng(seed)
    layout = random_layout(seed, n=2)
    w = layout.world
    R_tool, p_tool = _random_pose(rng)
    R_head, p_head = _random_pose(rng)
    R_fixed, p_fixed = _random_pose(rng)
    glass = URIRef(individual(w, layout.objects[1].name))
    moved = (layout.base[0] + 0.7, layout.base[1] - 0.4, 0.0, layout.base[3] + 1.0)
    extra = [(stating.tool_facts(str(ARM), p_tool.tolist(), R_tool.tolist()) + [(GRIPPER, PMK.holds, glass)], []),
             (_eye_facts(HEAD, R_head, p_head) + _eye_facts(FIXED, R_fixed, p_fixed), []),
             (robot_facts(w, layout.robot, moved), robot_facts(w, layout.robot, layout.base))]
    write_run(tmp_path / "run.mcap", layout, extra=extra)
    export(Recording.load(tmp_path / "run.mcap"), tmp_path / "fox.mcap")
    fx = read_export(tmp_path / "fox.mcap")
    parents = {c: p for _, p, c, _ in fx.tf}
    assert parents["tiago/TIAGo_Arm"] == "tiago" and parents["TIAGo_HeadCamera"] == "tiago"
    assert parents["FixedCamera"] == "world"  # mounted on the lab, not on a robot
    end = max(x[0] for x in fx.tf)
    for frame, R, p in (("tiago/TIAGo_Arm", R_tool, p_tool), ("TIAGo_HeadCamera", R_head, p_head),
                        ("FixedCamera", R_fixed, p_fixed)):
        for at in (_stamp(fx, frame), end):  # when stated, and after the base moved
            assert fx.reaches_world(frame, at), (frame, at)
            T = _world_pose(fx, frame, at)
            assert np.allclose(T[:3, :3], R, atol=1e-9) and np.allclose(T[:3, 3], p, atol=1e-9), frame
    base = _world_pose(fx, "tiago", end)
    assert np.allclose(base[:3, 3], moved[:3]) and math.cos(math.atan2(base[1, 0], base[0, 0]) - moved[3]) == pytest.approx(1)
    scene = fx.last("/beliefs")
    (tool,) = [e for e in scene.entities if e.id.startswith("tool/")]
    sphere = tool.spheres[0].pose.position
    assert (sphere.x, sphere.y, sphere.z) == pytest.approx(tuple(p_tool), abs=1e-9)
    assert tool.texts[0].text == f"TIAGo_Arm holding {layout.objects[1].name}"
    for _, schema, m in fx.topics["/beliefs"]:
        assert all(fx.reaches_world(e.frame_id, ns(e.timestamp)) for e in m.entities)


def test_malformed_state_is_named_and_changes_nothing_else(tmp_path):
    layout = random_layout(21, n=2)
    R, p = _random_pose(np.random.default_rng(21))
    good = stating.tool_facts(str(ARM), p.tolist(), R.tolist())
    zero = [(s, q, Literal(0.0)) if q in (PMK.toolQX, PMK.toolQY, PMK.toolQZ, PMK.toolQW) else (s, q, o)
            for s, q, o in stating.tool_facts(str(IOC.YuMi_LeftArm), p.tolist(), R.tolist())]
    flat = _eye_facts(HEAD, np.eye(3)[:, [2, 1, 2]], p)  # image x along the optical axis
    part = _eye_facts(FIXED, R, p)[:5]  # four of its nine numbers missing
    write_run(tmp_path / "run.mcap", layout, extra=[(good + zero + flat + part, [])])
    done = export(Recording.load(tmp_path / "run.mcap"), tmp_path / "fox.mcap")
    b = done.scenes["/beliefs"]
    assert [t.frame for t in b.tools] == ["tiago/TIAGo_Arm"] and b.eyes == ()
    text = "\n".join(b.problems)
    assert "YuMi_LeftArm" in text and "norm" in text and "TIAGo_HeadCamera" in text and "FixedCamera" in text
    fx = read_export(tmp_path / "fox.mcap")
    assert {c for _, _, c, _ in fx.tf} == {"tiago", "tiago/TIAGo_Arm"}
    assert {o.name for o in layout.objects} <= {e.id for e in fx.last("/beliefs").entities}


def test_each_stated_step_is_a_log_entry_with_its_outcome(tmp_path):
    layout = random_layout(31, n=2)
    w, t0 = layout.world, 1_800_000_000_400_000_000
    steps = [Step(action="pick", robot="r", pddl=f"(pick tiago_arm {layout.objects[1].name} pr1 mainTable)"),
             Step(action="navigate", robot="r", pddl="(navigate tiago table customer)")]
    extra = []
    for k, (step, outcome, why) in enumerate(zip(steps, ("done", "failed"), ("lifted 9 cm", "the base did not get there"))):
        s, started = stating.step_facts(w, "tiago", step, t0 + k * 10**9)
        extra += [(started, []), (stating.end_facts(s, outcome, why, t0 + k * 10**9 + 5 * 10**8), [])]
    write_run(tmp_path / "run.mcap", layout, extra=extra)
    export(Recording.load(tmp_path / "run.mcap"), tmp_path / "fox.mcap")
    logs = [(ns(m.timestamp), m.level, m.message) for _, _, m in read_export(tmp_path / "fox.mcap").topics["/log"]]
    steps_logged = [x for x in logs if x[2].startswith("step ")]
    assert [(t, m) for t, _, m in steps_logged] == [
        (t0, f"step started: {steps[0].pddl}"), (t0 + 5 * 10**8, f"step done: {steps[0].pddl}: lifted 9 cm"),
        (t0 + 10**9, f"step started: {steps[1].pddl}"),
        (t0 + 15 * 10**8, f"step failed: {steps[1].pddl}: the base did not get there")]
    assert [lvl for _, lvl, _ in steps_logged] == [2, 2, 2, 4]  # info, and error for the failed one


# --- pmk_net.robot.stating on an executor stand-in (one algorithm) -----------------------------

class _Knowledge:
    def __init__(self, fail: bool = False) -> None:
        self.deltas: list[tuple[list, list]] = []
        self.fail = fail

    def assert_facts(self, add=(), remove=()):
        if self.fail:
            raise PmkError("the agent is stopping")
        self.deltas.append((list(add), list(remove)))

    def ask(self, predicate, args):
        return type("Reply", (), {"answers": []})()


class _World:
    def __init__(self) -> None:
        self.tcp = [0.4, 0.1, 0.9]

    def robot_state(self, robot):
        return {"arms": {"arm": {"tcp_position": list(self.tcp), "tcp_rotation": np.eye(3).tolist()}}}


class _Executor:
    def __init__(self, k) -> None:
        self.k, self.world, self.world_name = k, _World(), "wst"
        self.body = type("Body", (), {"robot": "tiago", "arm_names": {str(ARM): None}})()

    def _pick(self, step, sv):
        self.world.tcp[2] += self.lift
        return "lifted"

    def _place(self, step, sv):
        from pmk_net.robot.execution import StepFailed
        raise StepFailed(step, "not seen at pr1")


def test_stating_a_step_its_outcome_and_only_a_moved_arm():
    x = _Executor(_Knowledge())
    x.lift = 0.05
    assert stating.run(x, Step(action="pick", robot="r", pddl="(pick a b)"), None) == "lifted"
    (start, _), (end, removed) = x.k.deltas
    s = start[0][0]
    assert len(start) == 5 and (s, PMK.stepText, Literal("(pick a b)")) in start and removed == []
    assert {(p, o.toPython()) for _, p, o in end if p in (PMK.stepOutcome, PMK.stepReason)} == {
        (PMK.stepOutcome, "done"), (PMK.stepReason, "lifted")}
    assert {p for _, p, _ in end} >= set(stating.TOOL_PROPS) and len(end) == 3 + 7
    assert [o.toPython() for _, p, o in end if p == PMK.toolZ] == [pytest.approx(0.95)]
    x.lift = 0.001  # under stating.MOVED: not restated
    stating.run(x, Step(action="pick", robot="r", pddl="(pick a b)"), None)
    assert len(x.k.deltas[-1][0]) == 3 and x.k.deltas[-1][1] == []
    x.lift = 0.01
    stating.run(x, Step(action="pick", robot="r", pddl="(pick a b)"), None)
    add, remove = x.k.deltas[-1]
    assert len(add) == 10 and {p for _, p, _ in remove} == set(stating.TOOL_PROPS)
    with pytest.raises(PmkError, match="not seen at pr1"):
        stating.run(x, Step(action="place", robot="r", pddl="(place a)"), None)
    end = dict((p, o.toPython()) for _, p, o in x.k.deltas[-1][0])
    assert end[PMK.stepOutcome] == "failed" and end[PMK.stepReason] == "not seen at pr1"


def test_stating_never_fails_a_step():
    x = _Executor(_Knowledge(fail=True))
    x.lift = 0.05
    assert stating.run(x, Step(action="pick", robot="r", pddl="(pick a b)"), None) == "lifted"
    x.world.robot_state = lambda robot: (_ for _ in ()).throw(PmkError("the world does not answer"))
    x.k.fail = False
    assert stating.run(x, Step(action="pick", robot="r", pddl="(pick a b)"), None) == "lifted"
    assert len(x.k.deltas) == 2 and len(x.k.deltas[-1][0]) == 3  # the step, without tool points
    with pytest.raises(PmkError):
        stating.tool_facts(str(ARM), [0.0, float("nan"), 1.0], np.eye(3).tolist())
