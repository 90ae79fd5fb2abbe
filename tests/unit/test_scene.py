"""Scene files: parsing, class-level facts from the ontology, and every kind of error."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from rdflib import Literal

from pmk_net.errors import SceneError
from pmk_net.knowledge.ontology import load_ontology
from pmk_net.sim.scene import load_scene, parse_scene
from pmk_net.vocab import IOC, PMK

SCENES = Path(__file__).resolve().parents[2] / "scenes"
ONTO = load_ontology()

BASE = """
[world]
name = "t"

[[object]]
id = "mainTable"
class = "MainTable"
tag = 6
position = [0.0, 0.4, 0.0]

[[object]]
id = "can01"
class = "Can"
tag = 5
position = [0.1, 0.4, 0.765]
{extra}
[[robot]]
id = "yumi"
class = "YuMi"
position = [0.0, 0.0, 0.765]

[customer]
position = [2.0, 1.0, 0.0]
"""


def _class_value(cls: str, prop: object) -> float:
    """A class-level fact read straight from the ontology graph (no scene code involved)."""
    values = [o.toPython() for o in ONTO.objects(IOC[cls], prop) if isinstance(o, Literal)]
    assert len(values) == 1, (cls, prop, values)
    return float(values[0])


def _parse(text: str, file: str = "bad.toml"):
    return parse_scene(text, file, ontology=ONTO)


def _error(text: str) -> SceneError:
    with pytest.raises(SceneError) as info:
        _parse(text)
    assert info.value.file == "bad.toml"
    assert str(info.value).startswith("bad.toml: ")
    return info.value


@pytest.mark.parametrize("name", ["ioclab.toml", "ioclab-coffee.toml", "test-kitchen.toml"])
def test_shipped_scenes_parse_with_ontology_sizes(name: str) -> None:
    scene = load_scene(SCENES / name)
    assert scene.world
    for obj in scene.objects:
        height = _class_value(obj.cls, PMK.height)
        assert obj.size[2] == pytest.approx(height)
        lo, hi = obj.aabb()
        assert hi[2] - lo[2] == pytest.approx(height)
        if not obj.static:
            assert obj.mass == pytest.approx(_class_value(obj.cls, PMK.mass))
        assert obj.tag == int(_class_value(obj.cls, PMK.tagId))


def test_catalogue_knows_identities_but_no_object_positions() -> None:
    scene = load_scene(SCENES / "ioclab.toml")
    cat = scene.catalogue()
    assert {o.id for o in cat.objects} == {o.id for o in scene.objects}
    for entry in cat.objects:
        fields = {f.name for f in dataclasses.fields(entry)}
        assert not fields & {"position", "yaw", "aabb"}
        assert entry.iri.endswith("/" + entry.id)
        assert cat.by_tag(entry.tag) == entry
    assert {r.id for r in cat.robots} == {"yumi", "tiago"}
    assert cat.customer == scene.customer


def test_overrides_win_over_class_facts() -> None:
    scene = _parse(BASE.format(extra="""
[[object]]
id = "can02"
class = "Can"
tag = 11
position = [-0.2, 0.4, 0.765]
size = [0.06, 0.06, 0.2]
mass = 0.25
state = "empty"
"""))
    can = scene.object("can02")
    assert can.size == (0.06, 0.06, 0.2) and can.mass == 0.25 and can.state == "empty"
    assert scene.object("can01").mass == pytest.approx(_class_value("Can", PMK.mass))


def test_unknown_class() -> None:
    err = _error(BASE.replace('class = "Can"', 'class = "Teapot"').format(extra=""))
    assert "object[1] ('can01')" in err.entry and "Teapot" in err.expected and "WineGlass" in err.expected


def test_unknown_key() -> None:
    err = _error(BASE.replace('tag = 5', 'tag = 5\ncolor = "red"').format(extra=""))
    assert err.entry == "object[1] ('can01')" and "'color'" in err.expected


def test_unknown_top_level_key() -> None:
    err = _error(BASE.format(extra="") + "\n[lights]\non = true\n")
    assert err.entry == "top level" and "'lights'" in err.expected


def test_missing_field() -> None:
    err = _error(BASE.replace('position = [0.1, 0.4, 0.765]\n', '').format(extra=""))
    assert err.entry == "object[1] ('can01')" and "'position'" in err.expected and "missing" in err.expected


def test_missing_customer() -> None:
    text = BASE.format(extra="").split("[customer]")[0]
    assert _error(text).entry == "[customer]"


def test_object_inside_a_table() -> None:
    err = _error(BASE.replace("[0.1, 0.4, 0.765]", "[0.1, 0.4, 0.5]").format(extra=""))
    assert "intersect" in err.expected and "mainTable" in err.expected


def test_floating_object() -> None:
    err = _error(BASE.replace("[0.1, 0.4, 0.765]", "[0.1, 0.4, 0.9]").format(extra=""))
    assert err.entry == "object[1] ('can01')" and "floating" in err.expected


@pytest.mark.parametrize("z, words", [(0.75, "below the top of 'mainTable'"), (0.5, "below the top")])
def test_an_overlap_names_the_movable_entry_and_the_other(z: float, words: str) -> None:
    # the can (entry 1) sinks into the fixed table (entry 0): the can is what must move
    err = _error(BASE.replace("[0.1, 0.4, 0.765]", f"[0.1, 0.4, {z}]").format(extra=""))
    assert err.entry == "object[1] ('can01')"
    assert "'mainTable' (object[0] ('mainTable'))" in err.expected and words in err.expected
    depth = 0.765 - z
    assert f"{depth:.3f} m" in err.expected


def test_of_two_movable_objects_the_later_entry_is_named() -> None:
    err = _error(BASE.format(extra="""
[[object]]
id = "cup01"
class = "Cup"
tag = 9
position = [0.12, 0.41, 0.765]
"""))
    assert err.entry == "object[2] ('cup01')" and "'can01' (object[1] ('can01'))" in err.expected
    assert "clear of 'can01'" in err.expected and "intersect" in err.expected


def test_object_standing_in_an_open_box_is_fine_but_not_through_its_wall() -> None:
    box = """
[[object]]
id = "box01"
class = "Box"
tag = 3
position = [-0.2, 0.4, 0.765]

[[object]]
id = "cup01"
class = "Cup"
tag = 9
position = [{x}, 0.4, 0.775]
"""
    scene = _parse(BASE.format(extra=box.format(x=-0.2)))
    assert scene.object("cup01").position[2] == 0.775
    err = _error(BASE.format(extra=box.format(x=-0.33)))
    assert "intersect" in err.expected
    assert err.entry == "object[3] ('cup01')" and "within the walls, on the floor at z = 0.775" in err.expected


@pytest.mark.parametrize("change, entry, words", [
    (('tag = 5', 'tag = "five"'), "object[1] ('can01')", "tag"),
    (('[0.1, 0.4, 0.765]', '[0.1, 0.4]'), "object[1] ('can01')", "[x, y, z]"),
    (('tag = 5', 'tag = 6'), "tag 6", "unique"),
    (('id = "can01"', 'id = "mainTable"'), "object 'mainTable'", "unique"),
    (('class = "YuMi"', 'class = "Baxter"'), "robot[0] ('yumi')", "YuMi"),
    (('name = "t"', 'name = "Bad World"'), "[world] name", "invalid world"),
    (('yaw', 'yaw'), None, None),
])
def test_bad_values(change: tuple[str, str], entry: str | None, words: str | None) -> None:
    text = BASE.replace(*change).format(extra="")
    if entry is None:
        _parse(text)
        return
    err = _error(text)
    assert err.entry == entry and words in err.expected


def test_bad_toml_and_missing_file(tmp_path: Path) -> None:
    err = _error("[world\nname=")
    assert err.entry == "file" and "TOML" in err.expected
    with pytest.raises(SceneError, match="nope.toml: file"):
        load_scene(tmp_path / "nope.toml")


def test_error_names_the_file_on_disk(tmp_path: Path) -> None:
    path = tmp_path / "kitchen.toml"
    path.write_text(BASE.replace('class = "Can"', 'class = "Teapot"').format(extra=""))
    with pytest.raises(SceneError) as info:
        load_scene(path, ontology=ONTO)
    assert info.value.file == str(path) and str(path) in str(info.value)
