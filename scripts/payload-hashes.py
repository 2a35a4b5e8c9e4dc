#!/usr/bin/env python3
"""Per-topic payload hashes of a recording, for checking that a structural change keeps the
built-in rigs' lockstep recordings bit-identical: run it on a recording made before the change
and on one made after, and compare the outputs.

Prints one line per topic: its name, its message count and the first 16 hex digits of the
SHA-256 over every message's payload in log-time order. Needs Python's `mcap` package.

Usage: scripts/payload-hashes.py RUN.mcap
"""
import hashlib
import sys

from mcap.reader import make_reader

hashes, counts = {}, {}
with open(sys.argv[1], "rb") as f:
    for _schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
        hashes.setdefault(channel.topic, hashlib.sha256()).update(message.data)
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
for topic in sorted(hashes):
    print(f"{topic} {counts[topic]} {hashes[topic].hexdigest()[:16]}")
