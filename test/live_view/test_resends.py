"""When a quiet latched state topic sends its last message again (RESEND_QUIET_S)."""

from cellworld_ros.ros.live_view import RESEND_QUIET_S, Resends


def looks(resends: Resends, until: float, version: int | None = 7, every: float = 0.25) -> list:
    """The times at which a look every ``every`` seconds, up to ``until``, finds it due."""
    return [i * every for i in range(int(until / every) + 1) if resends.due(i * every, version)]


def test_a_quiet_state_topic_goes_out_again_three_times_then_never():
    resends = Resends()
    resends.restart(0.0, 7)
    assert looks(resends, 60.0) == list(RESEND_QUIET_S) == [1.0, 3.0, 7.0]


def test_nothing_goes_out_again_before_a_first_message_or_once_the_world_changed():
    assert looks(Resends(), 60.0) == []  # nothing was sent: nothing to repeat
    stepping = Resends()
    stepping.restart(0.0, 7)
    assert looks(stepping, 60.0, version=8) == []  # a stepping world: never a repeat


def test_a_new_message_or_subscriber_starts_the_count_again():
    resends = Resends()
    resends.restart(0.0, 7)
    assert resends.due(1.0, 7) and not resends.due(2.0, 7)
    resends.restart(2.5, 7)
    assert [t for t in (3.0, 3.5, 4.5, 5.5, 9.5, 20.0) if resends.due(t, 7)] == [3.5, 5.5, 9.5]
