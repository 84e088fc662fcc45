"""Read HdrHistogram interval logs with the Python reader (PyPI `hdrhistogram`, module `hdrh`),
for the Cadence tests.

usage: python3 hlog_summary.py FILE...

Prints one JSON object: per file, the StartTime and BaseTime the reader found (s since the Unix
epoch), the significant digits of the intervals, and per interval its start (absolute, s), end,
count, p99 and max (ns). Exit status 3 when `hdrh` is not installed.
"""
import json
import sys

try:
    from hdrh.histogram import HdrHistogram
    from hdrh.log import HistogramLogReader
except ImportError:
    print("hdrhistogram (PyPI) is not installed", file=sys.stderr)
    sys.exit(3)


def summarise(path):
    reader = HistogramLogReader(path, HdrHistogram(1, 1_000_000_000, 3))
    intervals = []
    digits = set()
    while True:
        h = reader.get_next_interval_histogram()
        if h is None:
            break
        digits.add(h.significant_figures)
        intervals.append({
            "start_s": h.get_start_time_stamp() / 1000.0,
            "end_s": h.get_end_time_stamp() / 1000.0,
            "count": h.get_total_count(),
            "p99_ns": h.get_value_at_percentile(99.0),
            "max_ns": h.get_max_value(),
        })
    reader.close()
    return {
        "start_time_s": reader.start_time_sec,
        "base_time_s": reader.base_time_sec,
        "significant_figures": sorted(digits),
        "intervals": intervals,
    }


print(json.dumps({p: summarise(p) for p in sys.argv[1:]}))
