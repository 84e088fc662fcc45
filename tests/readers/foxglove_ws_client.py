"""A Foxglove WebSocket protocol client (PyPI `websockets`), for the Cadence tests and for
measuring what a connected viewer costs.

usage: python3 foxglove_ws_client.py URL [--seconds S] [--subscribe TOPIC,...|all]

Connects with the protocol's subprotocol, reads the server info and the advertisements,
subscribes to the topics asked (default /state and /tf), and counts the message frames of each
for S seconds (default 2). Prints one JSON object: the subprotocol, the advertised topics with
their encoding and schema name (and, for JSON schemas, the required keys), the messages
received per topic, and the first JSON message of each JSON topic. Exit status 3 when
`websockets` is not installed, 4 when the server cannot be reached.
"""
import argparse
import asyncio
import json
import struct
import sys

try:
    import websockets
except ImportError:
    print("websockets (PyPI) is not installed", file=sys.stderr)
    sys.exit(3)


async def run(url, seconds, wanted):
    try:
        ws = await websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None)
    except OSError as e:
        print(f"cannot connect to {url}: {e}", file=sys.stderr)
        sys.exit(4)
    out = {"subprotocol": ws.subprotocol, "server": None, "advertised": {}, "received": {}, "first": {}}
    subs = {}
    async with ws:
        async def loop():
            async for msg in ws:
                if isinstance(msg, str):
                    m = json.loads(msg)
                    if m.get("op") == "serverInfo":
                        out["server"] = m.get("name")
                    elif m.get("op") == "advertise":
                        new = []
                        for c in m["channels"]:
                            entry = {"encoding": c["encoding"], "schemaName": c["schemaName"]}
                            if c.get("schemaEncoding") == "jsonschema":
                                entry["required"] = json.loads(c["schema"]).get("required", [])
                            out["advertised"][c["topic"]] = entry
                            if wanted == "all" or c["topic"] in wanted:
                                sid = len(subs) + 1
                                subs[sid] = (c["topic"], c["encoding"])
                                new.append({"id": sid, "channelId": c["id"]})
                        if new:
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif msg[0] == 1:  # message data: opcode, subscription id, log time, payload
                    sid, _log_time = struct.unpack_from("<IQ", msg, 1)
                    topic, encoding = subs.get(sid, ("?", ""))
                    out["received"][topic] = out["received"].get(topic, 0) + 1
                    if encoding == "json" and topic not in out["first"]:
                        out["first"][topic] = json.loads(msg[13:])
        try:
            await asyncio.wait_for(loop(), seconds)
        except asyncio.TimeoutError:
            pass
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("url")
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--subscribe", default="/state,/tf")
    a = p.parse_args()
    wanted = "all" if a.subscribe == "all" else set(a.subscribe.split(","))
    print(json.dumps(asyncio.run(run(a.url, a.seconds, wanted))))


main()
