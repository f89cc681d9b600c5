"""The kit has each shape once, with the executive's fakes (no ROS): a close look that sees a held
piece best as a shape already inserted says its hold is wrong (the piece is put down and grasped
again before any insertion), and an insertion taken as in while its spot was hidden, then found on
the table, still counts as one that followed a close look (the next doubtful look puts it down
instead of inserting it the same way again)."""

from _executive_fixtures import FakeGeometry, InsertShadowView, TippedWorld, run_executive

from dual_arm_htn.perception.book import BeliefBook


def test_a_close_look_that_sees_an_inserted_shape_puts_the_piece_down_before_inserting_it():
    """The triangle is in; the held octagram's close look sees a triangle: the kit holds one
    triangle, so the look fits no shape in play and its yaw (measured for the triangle) says
    nothing. The piece is put down and grasped again at once, never released at a cavity held
    that way."""
    w = TippedWorld(tipped="1", looks_like="triangle")
    res, w, events = run_executive("D", examine=True, world=w, geometry=FakeGeometry())
    assert res.solved, (res.reason, events)
    assert w.put_downs == ["1"], events
    assert [b for b, _ in w.releases].count("1") == 1, w.releases  # only once, after the put-down
    assert sorted(w.inserted) == ["0", "1", "2"] and w.mistakes == 0
    assert any("no longer in play" in msg for _, _, msg in events), events


def test_a_misfit_found_after_a_hidden_insertion_counts_as_one_that_followed_a_look():
    """Blob 0 lies on its side and its close look confirms no shape; the picker at the insertion
    pose hides its spot, so its insertion is first taken as in, then the next view finds it on the
    table. That insertion followed a close look: the next doubtful look of it puts it down rather
    than inserting it the same way until the run's rounds run out."""
    w = TippedWorld(tipped="0")
    w.view = InsertShadowView()
    res, w, events = run_executive(
        "D", examine=True, world=w, geometry=FakeGeometry(), max_rounds=30
    )
    assert w.put_downs == ["0"], events
    assert res.solved, (res.reason, events)
    assert [b for b, _ in w.releases].count("0") == 2, w.releases
    assert w.mistakes == 0


def test_the_book_keeps_a_spent_look_until_a_view_settles_the_piece():
    """went_in spends the close view; a later did_not_go_in (the piece found on the table) still
    counts a misfit after a look, and hold_in_doubt then puts the next doubtful hold down; once a
    view settles the piece in, nothing is left of that look."""
    book = BeliefBook(in_play=["triangle", "octagram", "hexagon"])
    book.examined["0"] = {"triangle": 0.3, "octagram": 0.35, "hexagon": 0.3}
    book.went_in("0", "octagram")
    book.took_out("octagram")
    book.did_not_go_in("0", "octagram")
    assert book.looked_misfits == {"0": 1}
    book.examined["0"] = {"triangle": 0.3, "octagram": 0.35, "hexagon": 0.3}
    book.in_hand["0"] = (None, 0.0)
    assert book.hold_in_doubt("0")
    book.examined["1"] = {"triangle": 0.9}
    book.went_in("1", "triangle")
    book.settled("1")
    book.did_not_go_in("1", "triangle")
    assert "1" not in book.looked_misfits


def test_a_look_that_sees_a_shape_out_of_play_puts_the_hold_in_doubt():
    """The kit's triangle is in: a held blob whose close view sees a triangle best is held wrongly
    (so is one that sees a shape the kit does not have); a blob whose view sees a shape in play,
    however poorly, is not (yet)."""
    book = BeliefBook(in_play=["triangle", "octagram", "hexagon"], inserted_shapes=["triangle"])
    for blob, row in (
        ("1", {"triangle": 0.9, "octagram": 0.3}),
        ("2", {"star": 0.8, "hexagon": 0.2}),
        ("3", {"triangle": 0.2, "octagram": 0.3}),
    ):
        book.examined[blob] = row
        book.in_hand[blob] = (None, 0.0)
    assert book.hold_in_doubt("1") and book.hold_in_doubt("2")
    assert not book.hold_in_doubt("3")
    book.put_down("1")
    assert not book.hold_in_doubt("1")
