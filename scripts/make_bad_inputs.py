#!/usr/bin/env python3
"""Writes the hostile inputs of issue #13's bad-input suite (omobot-cli/tests/bad_inputs.rs) into OUT_DIR.

Nothing here is a copied photo: the one image fixture, corrupt.jpg, is derived at run time from the
committed assets/images/bus.jpg (2000 bytes of its entropy-coded data overwritten), and everything
else is written from scratch. Oversized files are sparse (their size is set, not their bytes).
Standard library only.

Usage: python3 scripts/make_bad_inputs.py OUT_DIR

OUT_DIR/
  garbage-entry.json          bytes that are no outbox entry (case 1)
  outbox-file                 a plain file where an outbox folder should be (case 2)
  corrupt.jpg                 bus.jpg with 2000 bytes in its middle overwritten (case 8)
  zero-map.yaml               a map_server YAML whose image: is /dev/zero (case 7)
  huge-map.yaml               a map YAML over the 4 MiB bound (case 7)
  big-pgm-map.yaml            a valid map YAML whose image, huge-map.pgm, is over the 64 MiB bound (case 7)
  huge-people.json            a people file over the 4 MiB bound (case 7)
  huge-log.csv                a motor log over the 16 MiB bound (case 7)
  huge-dataset/               a CSV dataset whose manifest is over the 64 MiB bound (case 7)
  fifo.json                   a FIFO (case 7: non-regular files are refused, never read)
  people-outside.json         a person at (50, 2), outside the built-in home's 8 m x 6 m (case 10)
  people-in-wall.json         a person at (4.55, 1.0), inside the wall x 4.5-4.6, y 0-2 (case 10)
  people-syntax.json          a people file with a JSON syntax error (case 10)
  people-fallen.json          a fallen person on the built-in home's living-room floor, at (3.6, 3.5) (cases 2, 10)
  landmarks.json              a valid one-landmark file to go with the bad maps (case 7)
  identity.onnx               a valid ONNX model that is no pose model (one Identity node) (case 9)
  yolo-dataset/               YOLO layout: a label with class id 7 and image_labels.csv with two
                              conflicting rows for one image (case 9)
  logs/pwm_a.csv, pwm_b.csv   two small motor logs for fit-motors --plot (case 10)
  manifest.json               what was written, for the test to check
"""
import json
import os
import struct
import sys
import zlib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BUS = os.path.join(ROOT, "assets", "images", "bus.jpg")

MIB = 1 << 20
CONFIG_BOUND = 4 * MIB  # omobot_core::MAX_CONFIG_FILE_BYTES
MAP_IMAGE_BOUND = 64 * MIB  # omobot_patrol::MAX_MAP_IMAGE_BYTES
MOTOR_LOG_BOUND = 16 * MIB  # omobot_drive::MAX_MOTOR_LOG_BYTES
MANIFEST_BOUND = 64 * MIB  # omobot_eval::MAX_MANIFEST_BYTES


def write(path, data):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(path, mode) as f:
        f.write(data)


def sparse(path, size, head=b""):
    """A file of `size` bytes starting with `head`, the rest a hole."""
    with open(path, "wb") as f:
        f.write(head)
        f.truncate(size)


def corrupt_jpeg(src):
    """src's bytes with the 2000 bytes from its middle on overwritten by pseudo-random bytes (a fixed
    linear congruential sequence, the one omobot-vision's unit test uses): the lenient decoder shows
    the rest of the frame grey, PIL and libjpeg refuse the file."""
    data = bytearray(open(src, "rb").read())
    mid = len(data) // 2
    state = 0x2545F491
    for k in range(mid, mid + 2000):
        state = (state * 1664525 + 1013904223) & 0xFFFFFFFF
        data[k] = state >> 24
    return bytes(data)


def png(width, height, rgb):
    """A tiny solid-colour PNG (not a photo)."""
    raw = b"".join(b"\x00" + bytes(rgb) * width for _ in range(height))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def motor_log(gain):
    """A motor log: PWM (-255..255) then four wheel speeds (rad/s), no header, both directions;
    omega = gain * (|u| - 30) per wheel, signed as u."""
    rows = []
    for u in range(-255, 256, 15):
        w = gain * max(abs(u) - 30, 0) * (1 if u > 0 else -1)
        rows.append(",".join([str(u)] + [f"{w * k:.4f}" for k in (1.0, 0.98, 1.02, 0.99)]))
    return "\n".join(rows) + "\n"


def varint(n):
    out = bytearray()
    while True:
        b, n = n & 0x7F, n >> 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def field(number, value):
    """One protobuf field: an int as a varint, bytes/str as length-delimited."""
    if isinstance(value, int):
        return varint(number << 3) + varint(value)
    if isinstance(value, str):
        value = value.encode()
    return varint(number << 3 | 2) + varint(len(value)) + value


def non_pose_onnx():
    """A valid ONNX model that is no pose model: one Identity node, images [1, 3, 640, 640] in and
    the same tensor out (onnx.proto field numbers; protobuf written by hand)."""
    dims = b"".join(field(1, field(1, d)) for d in (1, 3, 640, 640))  # TensorShapeProto.dim.dim_value
    tensor_type = field(1, 1) + field(2, dims)  # elem_type FLOAT, shape
    value_info = lambda name: field(1, name) + field(2, field(1, tensor_type))  # noqa: E731
    node = field(1, "images") + field(2, "output0") + field(3, "identity") + field(4, "Identity")
    graph = field(1, node) + field(2, "not-a-pose-model") + field(11, value_info("images")) + field(12, value_info("output0"))
    opset = field(1, "") + field(2, 13)
    return field(1, 7) + field(2, "make_bad_inputs.py") + field(7, graph) + field(8, opset)


MAP_YAML = "image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out = os.path.abspath(sys.argv[1])
    os.makedirs(out, exist_ok=True)
    p = lambda *names: os.path.join(out, *names)  # noqa: E731

    # Case 1: an outbox entry overwritten with garbage.
    write(p("garbage-entry.json"), b"\x00\xff{not json at all\n" * 8)
    # Case 2: the outbox path is a plain file (root ignores permissions, a file cannot be a folder).
    write(p("outbox-file"), "I am a file, not the outbox folder\n")

    # Case 8: a corrupt JPEG derived from the committed picture.
    write(p("corrupt.jpg"), corrupt_jpeg(BUS))

    # Case 7: bounds and non-regular files.
    write(p("landmarks.json"), json.dumps({
        "landmarks": {"A": {"x": 1.0, "y": 1.0, "qz": 0.0, "qw": 1.0}},
        "dock": {"x": 0.5, "y": 0.5, "qz": 0.0, "qw": 1.0},
        "patrol_order": ["A"],
    }))
    write(p("zero-map.yaml"), MAP_YAML.format(image="/dev/zero"))
    sparse(p("huge-map.yaml"), CONFIG_BOUND + 1, MAP_YAML.format(image="huge-map.pgm").encode() + b"#")
    write(p("big-pgm-map.yaml"), MAP_YAML.format(image="huge-map.pgm"))
    sparse(p("huge-map.pgm"), MAP_IMAGE_BOUND + 1, b"P5\n8000 8400\n255\n")
    sparse(p("huge-people.json"), CONFIG_BOUND + 1, b"[")
    sparse(p("huge-log.csv"), MOTOR_LOG_BOUND + 1, b"100,1,1,1,1\n")
    os.makedirs(p("huge-dataset"), exist_ok=True)
    sparse(p("huge-dataset", "manifest.csv"), MANIFEST_BOUND + 1, b"image,label\n")
    if os.path.lexists(p("fifo.json")):
        os.remove(p("fifo.json"))
    os.mkfifo(p("fifo.json"))

    # Case 10: people files for the built-in home (8 m x 6 m from (0, 0); a wall at x 4.5-4.6, y 0-2).
    write(p("people-outside.json"), json.dumps([{"name": "ghost", "x": 50.0, "y": 2.0, "state": "upright"}]))
    write(p("people-in-wall.json"), json.dumps([{"name": "in-wall", "x": 4.55, "y": 1.0, "state": "fallen"}]))
    write(p("people-fallen.json"), json.dumps([{"name": "resident", "x": 3.6, "y": 3.5, "state": "fallen"}]))
    write(p("people-syntax.json"), '[{"name": "resident", "x": 7.3, "y": 4.4, "state": "upright",]\n')

    # Case 9: a YOLO dataset with an unknown class id and conflicting CSV rows.
    ds = p("yolo-dataset")
    for name, rgb in (("fall001.png", (200, 40, 40)), ("walk001.png", (40, 200, 40)), ("sit001.png", (40, 40, 200))):
        write(os.path.join(ds, "images", name), png(64, 48, rgb))
    write(os.path.join(ds, "labels", "fall001.txt"), "0 0.5 0.5 0.4 0.3\n")
    write(os.path.join(ds, "labels", "walk001.txt"), "7 0.5 0.5 0.2 0.6\n")
    write(os.path.join(ds, "labels", "sit001.txt"), "2 0.5 0.5 0.3 0.5\n")
    write(os.path.join(ds, "image_labels.csv"),
          "image,label,group\nimages/fall001.png,fall,g1\nimages/walk001.png,not-fall,g2\n"
          "images/sit001.png,not-fall,g3\nimages/sit001.png,fall,g3\n")

    # Case 9: a model that is no pose model.
    write(p("identity.onnx"), non_pose_onnx())

    # Case 10: two motor logs for fit-motors --plot.
    write(p("logs", "pwm_a.csv"), motor_log(0.045))
    write(p("logs", "pwm_b.csv"), motor_log(0.05))

    names = sorted(os.path.relpath(os.path.join(d, f), out) for d, _, fs in os.walk(out) for f in fs if f != "manifest.json")
    write(p("manifest.json"), json.dumps({"files": names}, indent=1))
    print(f"wrote {len(names)} fixtures into {out}")


if __name__ == "__main__":
    main()
