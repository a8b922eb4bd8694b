"""Mission recordings: every mission to one MCAP file, a catalogue, and replay.

- ``channels``: topics, record types and their JSON schemas (what a file holds)
- ``writer``: ``MissionRecording``, non-blocking ``record`` and ``close``
- ``reader``: ``read_recording`` and ``recording_info``, torn files included
- ``summary``: ``MissionSummary`` and its atomic sidecar ``<mission_id>.json``
- ``catalog``: ``MissionCatalog`` of a directory of recordings
- ``replay``: republishing a recording on Zenoh (``groundstation replay FILE``)

Nothing is imported here, so ``import groundstation.recording.reader`` does not
load zenoh.
"""
