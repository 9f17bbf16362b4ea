#!/usr/bin/env python3
"""Writes the wire seeds of tests/fuzz/corpus/{frame_decoder,session}: framed envelopes, encoded
by hand (no protobuf module needed). The text seeds (options, world, PLY, YAML) are copies of real
files and small hand-written cases, checked in as they are. Run from the repository root."""
import os
import struct


def varint(n):
    out = b""
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out += bytes([b | 0x80])
        else:
            return out + bytes([b])


def key(field, wire):
    return varint((field << 3) | wire)


def v(field, n):
    return key(field, 0) + varint(n)


def d(field, x):
    return key(field, 1) + struct.pack("<d", x)


def s(field, payload):
    return key(field, 2) + varint(len(payload)) + payload


def frame(payload):
    return struct.pack(">I", len(payload)) + payload


def envelope(body_field, body):
    return v(1, 1700000000000000) + s(body_field, body)


def command(seq, kind_field, kind=b""):
    return envelope(20, v(1, seq) + s(kind_field, kind))


point = d(1, 0.3) + d(2, 0.05) + d(3, -0.2)
seeds = {
    "hello": envelope(10, v(1, 1) + s(2, b"rover_cli") + v(3, 1)),
    "heartbeat": envelope(13, v(1, 7)),
    "drive": command(1, 10, d(1, 0.4)),
    "drive_nan": command(2, 10, d(1, float("nan"))),
    "rotate": command(3, 11, d(1, -30.0)),
    "stop": command(4, 12),
    "take_authority": command(5, 13, v(1, 1)),
    "release_authority": command(6, 14),
    "home_arm": command(7, 15),
    "designate": command(8, 16, s(1, point) + d(2, 0.04)),
    "designate_click": command(9, 16, s(3, v(1, 3) + d(2, 120.5) + d(3, 200.0))),
    "acquire_id": command(10, 17, s(1, v(1, 42))),
    "image_point": command(11, 18, s(1, s(2, point))),
    "abrade": command(12, 19, s(1, v(1, 1))),
    "deploy": command(13, 20, s(1, s(2, point))),
    "trench": command(14, 21, d(1, 0.3) + d(2, 0.0) + d(3, 0.1) + d(4, 0.02)),
    "look": command(15, 30),
    "segment": command(16, 31, v(1, 1)),
    "empty_command": envelope(20, v(1, 17)),
    "welcome_from_client": envelope(11, v(1, 1)),
    "empty_envelope": b"",
}

root = "tests/fuzz/corpus"
for harness in ("frame_decoder", "session"):
    os.makedirs(f"{root}/{harness}", exist_ok=True)
for name, payload in seeds.items():
    # frame_decoder: byte 0 = limit 64 KiB (low nibble 12), pieces of 1 + 7*2 bytes.
    with open(f"{root}/frame_decoder/{name}", "wb") as f:
        f.write(bytes([0x2C]) + frame(payload))
    if name == "hello":
        continue
    # session: byte 0 = 0 (the harness sends its own hello first), then the frames.
    with open(f"{root}/session/{name}", "wb") as f:
        f.write(bytes([0]) + frame(payload) + frame(seeds["heartbeat"]))
with open(f"{root}/frame_decoder/stream", "wb") as f:
    f.write(bytes([0x0C]) + b"".join(frame(p) for p in seeds.values()))
with open(f"{root}/frame_decoder/oversize", "wb") as f:
    f.write(bytes([0x00]) + struct.pack(">I", 1 << 20) + b"x" * 8)
with open(f"{root}/session/all_commands", "wb") as f:
    f.write(bytes([2]) + b"".join(frame(p) for n, p in seeds.items() if n != "hello"))
with open(f"{root}/session/before_hello", "wb") as f:
    f.write(bytes([1]) + frame(seeds["drive"]))
with open(f"{root}/session/hello_twice", "wb") as f:
    f.write(bytes([0]) + frame(seeds["hello"]))
with open(f"{root}/session/oversize", "wb") as f:
    f.write(bytes([0]) + struct.pack(">I", 1 << 24))
with open(f"{root}/session/truncated", "wb") as f:
    f.write(bytes([0]) + frame(seeds["drive"])[:-3])
