"""A Zenoh subscriber (PyPI `eclipse-zenoh`) for the Cadence bridge: the tests run it, and it
is the few lines a dashboard in Python needs.

usage: python3 zenoh_client.py ENDPOINT KEY [--seconds S] [--count N]

Opens a Zenoh session in client mode with multicast scouting and gossip off, connected only
to ENDPOINT (tcp/127.0.0.1:PORT, the bridge's `listen`), subscribes to KEY (for instance
cadence/seed000-mpc-ism/json/state), and collects the JSON messages for S seconds (default 5)
or until N have arrived. Prints one JSON object: the count, the ticks in arrival order, the
encoding of the first sample and the first message. Exit status 3 when `eclipse-zenoh` is not
installed, 4 when the endpoint cannot be reached.
"""
import argparse
import json
import sys
import time

try:
    import zenoh
except ImportError:
    print("eclipse-zenoh (PyPI) is not installed", file=sys.stderr)
    sys.exit(3)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("endpoint")
    ap.add_argument("key")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--count", type=int, default=0)
    a = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([a.endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    try:
        session = zenoh.open(conf)
    except Exception as e:  # zenoh raises its own error type when nothing answers
        print(f"cannot open a session to {a.endpoint}: {e}", file=sys.stderr)
        sys.exit(4)
    ticks, first, encoding = [], None, None
    with session:
        sub = session.declare_subscriber(a.key)
        t_end = time.monotonic() + a.seconds
        while time.monotonic() < t_end and not (a.count and len(ticks) >= a.count):
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.001)
                continue
            msg = json.loads(sample.payload.to_bytes())
            if first is None:
                first, encoding = msg, str(sample.encoding)
            ticks.append(msg["header"]["tick"])
        sub.undeclare()
    print(json.dumps({"count": len(ticks), "ticks": ticks, "encoding": encoding, "first": first}))


if __name__ == "__main__":
    main()
