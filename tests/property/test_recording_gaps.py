"""The recorder's account of what it lacks (pmk_net.recording.gaps), against a plain set model:
whatever order seqs arrive in, with whatever announcements, ``missing`` is exactly the seqs
between the first recorded and the highest announced that were not recorded, and asking for
``due`` ranges, then recording them, leaves nothing missing."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from pmk_net.recording.gaps import MAX_RANGE, Gaps

events = st.lists(st.tuples(st.sampled_from(["rec", "ann"]), st.sampled_from(["a", "b"]),
                            st.integers(1, 60)), max_size=80)


def expand(ranges):
    return {s for lo, hi in ranges for s in range(lo, hi + 1)}


@settings(max_examples=300, deadline=None)
@given(events)
def test_missing_is_exactly_what_lies_between_first_recorded_and_highest_announced(evs):
    g = Gaps(grace=0.0)
    first, have, top = {}, {}, {}
    for t, (kind, w, seq) in enumerate(evs):
        if kind == "rec":
            fresh = g.recorded(w, seq, float(t))
            assert fresh == (seq not in have.get(w, set()) and seq >= first.get(w, seq))
            first.setdefault(w, seq)
            if seq >= first[w]:
                have.setdefault(w, set()).add(seq)
            top[w] = max(top.get(w, 0), seq)
        else:
            g.announced(w, seq, float(t))
            if w in first:
                top[w] = max(top[w], seq)
    for w in "ab":
        if w not in first:
            assert g.missing(w) == []
            continue
        want = set(range(first[w], top[w] + 1)) - have[w]
        ranges = g.missing(w)
        assert expand(ranges) == want
        assert all(lo <= hi for lo, hi in ranges)
        assert all(a[1] + 1 < b[0] for a, b in zip(ranges, ranges[1:])), "ranges disjoint, in order, not adjacent"
    assert g.total_missing() == sum(len(expand(g.missing(w))) for w in "ab")
    asked = g.due(1e9, final=True)
    assert all(hi - lo + 1 <= MAX_RANGE for _, lo, hi in asked)
    for w, lo, hi in asked:
        for s in range(lo, hi + 1):
            assert g.recorded(w, s, 1e9)
    assert g.total_missing() == 0 and g.incomplete() == {}


def test_a_gap_waits_its_grace_and_is_asked_again_only_after_another():
    g = Gaps(grace=2.0)
    g.recorded("w", 1, 0.0)
    g.recorded("w", 4, 0.5)  # 2 and 3 missing since t = 0.5
    assert g.due(2.0) == []
    assert g.due(2.5) == [("w", 2, 3)]
    assert g.due(3.0) == [], "asked at 2.5: the next ask waits another grace"
    assert g.due(3.0, final=True) == [("w", 2, 3)], "the final ask waits for nothing"
    g.announced("w", 6, 5.0)
    assert g.missing("w") == [(2, 3), (5, 6)]
    assert g.due(7.0) == [("w", 2, 3), ("w", 5, 6)]
    assert g.asked == 2 + 2 + 4


def test_long_gaps_are_asked_in_bounded_ranges():
    g = Gaps(grace=0.0)
    g.recorded("w", 1, 0.0)
    g.announced("w", 1 + 2 * MAX_RANGE + 5, 0.0)
    asked = g.due(0.0)
    assert [(lo, hi) for _, lo, hi in asked] == [(2, 1 + MAX_RANGE), (2 + MAX_RANGE, 1 + 2 * MAX_RANGE),
                                                 (2 + 2 * MAX_RANGE, 6 + 2 * MAX_RANGE)]


def test_a_writer_only_announced_is_never_asked_for():
    g = Gaps(grace=0.0)
    g.announced("ghost", 50, 0.0)
    assert g.due(10.0, final=True) == [] and g.missing("ghost") == []
