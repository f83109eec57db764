"""The files the HIL scripts leave for their checkers."""
import json


def read_events(path):
    """{name: wall clock s} of an events file: one "NAME SECONDS" line per event (hil_event in
    hil/tests/lib/preamble.sh)."""
    ev = {}
    with open(path) as f:
        for line in f:
            if line.strip():
                k, v = line.split()
                ev[k] = float(v)
    return ev


def read_plant_summary(path):
    """tank-plant's summary: the JSON object on the last line of its standard output."""
    with open(path) as f:
        return json.loads(f.read().strip().splitlines()[-1])
