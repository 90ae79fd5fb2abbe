"""The Tracker: successive observations become add/remove lists (remove first, then add)."""

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rdflib import Graph, Literal, URIRef

from pmk_net.errors import PerceptionError
from pmk_net.perception import Observation, Tracker
from pmk_net.perception.observe import observation_triples
from pmk_net.vocab import PMK, RDF

W = "https://w3id.org/pmk-net/world/t/"
CAM1, CAM2 = W + "fixedcam", W + "wristcam"


def obs(name="can1", x=0.5, y=0.1, yaw=0.0, t=1_000, sensor=CAM1, distance=1.0):
    return Observation(iri=W + name, class_iri="https://w3id.org/pmk-net/ioclab#Can", tag=5,
                       position=(x, y, 0.765), yaw=yaw, aabb_min=(x - 0.03, y - 0.03, 0.765),
                       aabb_max=(x + 0.03, y + 0.03, 0.915), sensor=sensor,
                       algorithm=W + "alg", time_ns=t, distance=distance, side_px=30.0)


def apply(graph, update):
    for t in update.remove:
        graph.remove(t)
    for t in update.add:
        graph.add(t)


def value(graph, name, p):
    vals = list(graph.objects(URIRef(W + name), p))
    assert len(vals) == 1, f"{name} {p}: {vals}"
    return vals[0].toPython()


def test_first_sight_adds_every_fact_and_nothing_else():
    t, g = Tracker(), Graph()
    up = t.update([obs()])
    apply(g, up)
    assert up.remove == [] and set(up.add) == set(observation_triples(obs()))
    assert up.source == {"sensor": CAM1, "algorithm": W + "alg"}
    assert value(g, "can1", PMK.positionX) == 0.5


def test_still_object_changes_nothing_until_refresh_then_only_last_seen():
    t, g = Tracker(refresh_ns=1_000_000), Graph()
    apply(g, t.update([obs(t=0)]))
    assert t.update([obs(t=10, x=0.5005)]).empty  # jitter below the threshold
    up = t.update([obs(t=2_000_000, x=0.5005)])
    assert {p for _, p, _ in up.add} == {PMK.lastSeenNs}
    assert {p for _, p, _ in up.remove} == {PMK.lastSeenNs}
    apply(g, up)
    assert value(g, "can1", PMK.lastSeenNs) == 2_000_000
    assert value(g, "can1", PMK.positionX) == 0.5  # the asserted pose stays


def test_moved_object_has_its_pose_replaced_not_accumulated():
    t, g = Tracker(), Graph()
    apply(g, t.update([obs(x=0.5)]))
    up = t.update([obs(x=0.62, t=2_000)])
    removed = {p for _, p, _ in up.remove}
    assert PMK.positionX in removed and RDF.type not in removed and PMK.tagId not in removed
    apply(g, up)
    assert value(g, "can1", PMK.positionX) == 0.62
    assert value(g, "can1", PMK.aabbMinX) == pytest.approx(0.59)
    assert value(g, "can1", PMK.lastSeenNs) == 2_000
    assert set(g) == t.facts()


def test_a_turn_beyond_the_threshold_is_a_move():
    t = Tracker(min_turn_rad=math.radians(2))
    t.update([obs(yaw=0.0)])
    assert t.update([obs(yaw=math.radians(1))]).empty
    assert not t.update([obs(yaw=math.radians(5))]).empty


def test_an_object_out_of_view_keeps_its_last_seen_facts():
    t, g = Tracker(), Graph()
    apply(g, t.update([obs("can1"), obs("glass1", x=0.2)]))
    before = set(g)
    for k in range(5):  # several frames without can1
        apply(g, t.update([obs("glass1", x=0.2, t=1_000 + k)]))
    assert {tr for tr in before if tr[0] == URIRef(W + "can1")} <= set(g)


def test_another_sensor_seeing_a_still_object_takes_over_perceived_by():
    t, g = Tracker(), Graph()
    apply(g, t.update([obs()]))
    up = t.update([obs(sensor=CAM2, t=1_001)])
    apply(g, up)
    assert str(value(g, "can1", PMK.perceivedBy)) == CAM2
    assert up.source["sensor"] == CAM2


def test_the_nearest_of_two_views_in_one_update_wins():
    t = Tracker()
    up = t.update([obs(x=0.50, sensor=CAM1, distance=1.2), obs(x=0.51, sensor=CAM2, distance=0.3)])
    assert (URIRef(W + "can1"), PMK.positionX, Literal(0.51)) in up.add
    assert (URIRef(W + "can1"), PMK.perceivedBy, URIRef(CAM2)) in up.add


def test_bad_input_raises_and_changes_nothing():
    t = Tracker()
    t.update([obs()])
    facts = t.facts()
    with pytest.raises(PerceptionError, match="Observation"):
        t.update([obs(x=0.9), "not an observation"])
    assert t.facts() == facts
    with pytest.raises(PerceptionError, match="non-negative"):
        Tracker(min_move_m=-1)


def test_class_change_replaces_the_type():
    t, g = Tracker(), Graph()
    apply(g, t.update([obs()]))
    apply(g, t.update([replace(obs(), class_iri="https://w3id.org/pmk-net/ioclab#Cup")]))
    assert [str(o) for o in g.objects(URIRef(W + "can1"), RDF.type)] == [
        "https://w3id.org/pmk-net/ioclab#Cup"]


FUNCTIONAL = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw, PMK.aabbMinX, PMK.aabbMaxZ,
              PMK.perceivedBy, PMK.lastSeenNs, PMK.tagId, RDF.type)

frames = st.lists(st.lists(st.tuples(st.sampled_from(["a", "b", "c"]),
                                     st.floats(-1, 1), st.floats(-3.1, 3.1),
                                     st.sampled_from([CAM1, CAM2]), st.floats(0.2, 2.0)),
                           max_size=5), max_size=12)


@settings(max_examples=150, deadline=None)
@given(frames=frames)
def test_any_sequence_of_frames_keeps_one_value_per_functional_property(frames):
    """Whatever is seen, in any order: the graph built from the updates equals the tracker's
    facts, each individual ever seen keeps exactly one value of each functional property, and
    that value is the last asserted pose."""
    t, g = Tracker(refresh_ns=5), Graph()
    for k, frame in enumerate(frames):
        seen = [obs(name, x=x, yaw=yaw, t=k * 3, sensor=s, distance=d)
                for name, x, yaw, s, d in frame]
        up = t.update(seen)
        assert not set(up.add) & set(up.remove)
        apply(g, up)
        assert set(g) == t.facts()
    for iri, last in t.known().items():
        for p in FUNCTIONAL:
            assert len(list(g.objects(URIRef(iri), p))) == 1, (iri, p)
        assert value(g, iri.rsplit("/", 1)[1], PMK.positionX) == last.position[0]


def test_footprints_read_back_what_the_tracker_asserted(tmp_path):
    from pmk_net.perception.pictures import footprints, top_view
    t, g = Tracker(), Graph()
    apply(g, t.update([obs("can1", x=0.5, yaw=0.3), obs("glass1", x=0.2, y=-0.1)]))
    got = {o.iri: o for o in footprints(g)}
    for iri, o in t.known().items():
        f = got[iri]
        assert (f.position, f.yaw, f.aabb_min, f.aabb_max, f.tag, f.sensor, f.time_ns) == (
            o.position, o.yaw, o.aabb_min, o.aabb_max, o.tag, o.sensor, o.time_ns)
    png = top_view(tmp_path / "top.png", got.values(), [(W + "can1", "right", W + "glass1")])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
