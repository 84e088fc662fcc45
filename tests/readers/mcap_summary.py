"""Summarise MCAP recordings with the official reader (PyPI `mcap`), for the Cadence tests.

usage: python3 mcap_summary.py FILE...

Prints one JSON object: per file, per topic the message count, the first and last log time,
whether log times are in order, and the stamp/t_s consistency; the metadata records; the
chunk compressions; and whether the file was complete (a killed logger's file has no summary:
it is read as a stream up to its last whole record). Exit status 3 when `mcap` is not
installed.
"""
import json
import sys

try:
    from mcap.records import Channel, Chunk, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
except ImportError:
    print("mcap (PyPI) is not installed", file=sys.stderr)
    sys.exit(3)


def records(path, emit_chunks):
    """The file's records in order; a file cut short ends at its last whole record."""
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=emit_chunks)
        try:
            for r in reader.records:
                yield r
        except Exception:  # a truncated record at the end of a killed logger's file
            return


def summarise(path):
    schemas, channels, topics, metadata = {}, {}, {}, {}
    for r in records(path, emit_chunks=False):
        if isinstance(r, Schema):
            schemas[r.id] = r
        elif isinstance(r, Channel):
            channels[r.id] = r
        elif isinstance(r, Metadata):
            metadata[r.name] = dict(r.metadata)
        elif isinstance(r, Message):
            channel = channels[r.channel_id]
            t = topics.setdefault(
                channel.topic,
                {"count": 0, "first_ns": None, "last_ns": None, "in_order": True,
                 "schema_encoding": schemas[channel.schema_id].encoding,
                 "message_encoding": channel.message_encoding,
                 "stamp_equals_t_s": True, "log_minus_stamp_ns": None},
            )
            if t["last_ns"] is not None and r.log_time < t["last_ns"]:
                t["in_order"] = False
            t["count"] += 1
            t["first_ns"] = r.log_time if t["first_ns"] is None else min(t["first_ns"], r.log_time)
            t["last_ns"] = r.log_time if t["last_ns"] is None else max(t["last_ns"], r.log_time)
            data = json.loads(r.data)
            stamp_ns = data["stamp"]["sec"] * 1_000_000_000 + data["stamp"]["nsec"]
            if abs(stamp_ns * 1e-9 - data["t_s"]) > 1e-6:
                t["stamp_equals_t_s"] = False
            if t["log_minus_stamp_ns"] is None:
                t["log_minus_stamp_ns"] = r.log_time - stamp_ns
    compressions = sorted({r.compression for r in records(path, emit_chunks=True) if isinstance(r, Chunk)})
    complete = True
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            complete = make_reader(f).get_summary() is not None
    except Exception:
        complete = False
    return {"topics": topics, "metadata": metadata, "compressions": compressions, "complete": complete}


print(json.dumps({p: summarise(p) for p in sys.argv[1:]}))
