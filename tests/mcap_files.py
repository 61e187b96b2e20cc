"""MCAP files that are not pm-axis recordings, written with the upstream writer, for the bad-input tests."""

from __future__ import annotations

from pathlib import Path


def other_programs_recording(path: Path) -> Path:
    """An MCAP file as another program writes it: one topic, no pm-axis metadata."""
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema(name="Other", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/other", message_encoding="json", schema_id=sid)
        w.add_message(cid, log_time=0, data=b"{}", publish_time=0)
        w.finish()
    return path
