"""Property tests of ``vocab.short``, the one IRI shortener: it gives the local name whether the
IRI ends in ``#Name`` or ``/Name``, and whatever mix of both separators comes before it."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st

from pmk_net.vocab import IOC, PMK, short

#: a local name: no separator in it (and not empty)
names = st.text(st.characters(blacklist_characters="#/", blacklist_categories=("Cs",)), min_size=1,
                max_size=12)
#: what comes before the last separator: a scheme, then path and fragment parts in any order
heads = st.builds(lambda scheme, parts: scheme + "".join(parts),
                  st.sampled_from(["https://w3id.org/pmk-net/", "http://x.org", "urn:x:", ""]),
                  st.lists(st.tuples(st.sampled_from("#/"), names).map("".join), max_size=4))


@settings(max_examples=300, deadline=None)
@given(heads, st.sampled_from("#/"), names)
def test_short_is_the_local_name_after_either_separator(head, sep, name):
    iri = head + sep + name
    assert short(iri) == name
    # the two orders of rsplit the copies used agree with it (and so with each other)
    assert iri.rsplit("/", 1)[-1].rsplit("#", 1)[-1] == name
    assert iri.rsplit("#", 1)[-1].rsplit("/", 1)[-1] == name


@settings(max_examples=100, deadline=None)
@given(names)
def test_text_without_a_separator_is_its_own_short_name(name):
    assert short(name) == name


def test_short_of_namespaced_terms_and_of_iris_with_both_separators():
    assert (short(PMK.Artifact), short(IOC.WineGlass)) == ("Artifact", "WineGlass")
    assert short("https://w3id.org/pmk-net/world/ioclab/wineglass01") == "wineglass01"
    assert short("https://x.org/a#frag/Name") == "Name"
    assert short("https://x.org/a/b#Name") == "Name"
