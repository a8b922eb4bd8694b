"""StatusTextRelay: in order, at most so many a second, the overflow counted."""

from vehicle_agent.status_texts import AUTOPILOT_TEXTS_WAITING, StatusTextRelay


def test_texts_go_out_in_order_at_most_per_s_a_second():
    relay = StatusTextRelay(per_s=2)
    assert relay.relay(["a", "b", "c"], 0.0) == ["a", "b"]
    assert relay.relay([], 0.5) == []  # the window is full
    assert relay.relay(["d"], 1.0) == ["c", "d"]
    assert relay.relay([], 2.0) == []


def test_beyond_the_waiting_limit_the_oldest_go_and_the_next_says_how_many():
    relay = StatusTextRelay(per_s=1)
    texts = [f"t{i}" for i in range(AUTOPILOT_TEXTS_WAITING + 3)]
    assert relay.relay(texts, 0.0) == ["t3 (3 earlier texts not relayed)"]
    assert relay.relay([], 1.0) == ["t4"]
