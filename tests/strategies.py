"""Hypothesis strategies for wire values and deltas of PROTOCOL.md."""

from __future__ import annotations

from hypothesis import strategies as st

XSD = "http://www.w3.org/2001/XMLSchema#"
BASE = "https://w3id.org/pmk-net/world/t/"

iris = st.builds(lambda a, b: f"{BASE}{a}/{b}", st.sampled_from(["glass", "can", "box", "table", "yumi"]),
                 st.text(alphabet="abcdefghij0123456789_-.~%", min_size=1, max_size=8))
predicates = st.sampled_from([f"https://w3id.org/pmk-net/pmk#{n}" for n in
                              ("positionX", "mass", "hasMaterial", "colour", "on", "tagId", "note")])
lexicals = st.text(max_size=20)
literals = st.one_of(
    st.integers(min_value=-(1 << 63), max_value=(1 << 63) - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.builds(lambda s: [s], lexicals),
    st.builds(lambda s: [s, XSD + "string"], lexicals),
    st.builds(lambda s: [s, "http://example.org/dt#custom"], lexicals),
    st.builds(lambda s: [str(s), XSD + "integer"], st.integers()),
    st.builds(lambda s, l: [s, None, l], lexicals, st.sampled_from(["en", "es", "ca", "en-GB"])),
)
objects = st.one_of(iris, literals)
wire_triples = st.tuples(iris, predicates, objects).map(list)
