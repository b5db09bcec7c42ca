"""Messages lost between a publisher's sequence numbers."""

from vs_recorder.loss import SequenceGaps


def test_gaps_between_sequence_numbers_are_the_messages_lost():
    g = SequenceGaps()
    assert [g.add(s) for s in (5, 6, 9, 10, 14)] == [0, 0, 2, 0, 3]
    assert g.lost == 5 and g.received == 5  # 7, 8, 11, 12, 13; before 5 is not counted


def test_a_second_publisher_makes_the_count_unknown():
    g = SequenceGaps()
    for s in (1, 2, 1, 3, 2):  # two publishers interleaved
        g.add(s)
    assert g.lost is None and g.received == 5


def test_no_sequence_number_makes_the_count_unknown():
    g = SequenceGaps()
    g.add(1)
    g.add(None)
    g.add(3)
    assert g.lost is None


def test_nothing_received_has_lost_nothing():
    assert SequenceGaps().lost == 0
