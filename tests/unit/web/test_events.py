"""The event log: journal entries in words, newest first; the SSE feed's parsing."""

import threading

import httpx

from web.events import EventFeed, EventLog, describe


def test_entries_read_as_sentences_and_warnings_are_marked() -> None:
    text, warning = describe(
        "vehicle_event",
        {"vehicle_id": "uav-02", "kind": "failsafe_entered", "failsafe": "geofence"},
    )
    assert (text, warning) == ("uav-02 failsafe entered geofence", True)
    text, warning = describe(
        "phase", {"mission_id": "m-1", "phase": "running", "reason": ""}
    )
    assert (text, warning) == ("mission m-1: running", False)
    assert describe(
        "command",
        {"vehicle_id": "uav-01", "kind": "land", "accepted": False, "reason": "busy"},
    )[1]
    assert (
        "start: started m-1"
        in describe(
            "action", {"who": "operator@x", "what": "start", "outcome": "started m-1"}
        )[0]
    )


def test_the_log_is_newest_first_and_bounded() -> None:
    log = EventLog(max_entries=3)
    for seq in range(1, 6):
        log.add(
            seq, "phase", 1.0e9 + seq, {"mission_id": f"m-{seq}", "phase": "running"}
        )
    assert [line.seq for line in log.lines()] == [5, 4, 3]
    assert log.last_seq == 5
    assert "m-5" in log.markdown().splitlines()[1]  # under the stream's status


def test_an_event_text_with_line_breaks_cannot_forge_a_line_of_the_log() -> None:
    log = EventLog(max_entries=10)
    forged = "text ok  \n12:00:00 **⚠ uav-01 failsafe entered battery_critical**"
    log.add(
        1,
        "vehicle_event",
        1.0e9,
        {
            "vehicle_id": "uav-02",
            "kind": "autopilot_text",
            "detail": forged + "\r\n\u2028\x1b[31m",
        },
    )
    rows = log.markdown().split("  \n")
    assert len(rows) == 2, rows  # the stream's status, then the one event
    assert "\n" not in rows[1]
    assert "\x1b" not in rows[1]
    assert "⏎" in rows[1]
    assert "\\*\\*⚠ uav-01" in rows[1], "its markup is shown, not rendered"


def test_the_feed_reads_server_sent_events_and_skips_telemetry() -> None:
    body = (
        ": connected\n\n"
        "event: phase\nid: 7\n"
        'data: {"seq": 7, "kind": "phase", "stamp_s": 1.0e9, '
        '"data": {"mission_id": "m-1", "phase": "takeoff"}}\n\n'
        'event: telemetry\ndata: {"stamp_s": 1.0, "vehicles": []}\n\n'
        'event: missed\ndata: {"entries": 4}\n\n'
    )
    stop = threading.Event()
    log = EventLog()
    requests: list[httpx.Request] = []

    def answer(request: httpx.Request) -> httpx.Response:
        requests.append(request)
        if len(requests) > 1:  # the reconnect after the stream ended
            stop.set()
            return httpx.Response(503)
        return httpx.Response(
            200, text=body, headers={"content-type": "text/event-stream"}
        )

    feed = EventFeed(
        "http://gs.test", log, stop, retry_s=0.01, transport=httpx.MockTransport(answer)
    )
    feed.run()

    texts = [line.text for line in log.lines()]
    assert texts == ["4 entries missed (slow page)", "mission m-1: takeoff"]
    assert log.last_seq == 7
    assert requests[0].url.path == "/api/v1/events"
    assert requests[1].url.params["since"] == "7"  # resumes after the last entry


def test_a_stream_that_needs_a_token_is_said_so() -> None:
    stop = threading.Event()
    log = EventLog()

    def answer(request: httpx.Request) -> httpx.Response:
        stop.set()
        return httpx.Response(401, json={})

    EventFeed("http://gs.test", log, stop, transport=httpx.MockTransport(answer)).run()
    assert "need a token" in log.markdown()
