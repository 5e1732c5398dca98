"""Read an array of one of snare's ParaView frames without VTK: the frames are VTK XML with
their values appended raw (`encoding="raw"`: after the `_` that opens the appended data, each
array's block at its `offset` is a little-endian UInt64 byte count and then its values)."""

import re
import struct


def floats(path, name="Points"):
    """The Float64 array `name` of the frame at `path` (the points: x, y, z of each, flat)."""
    data = open(path, "rb").read()
    head = data[: data.index(b'<AppendedData encoding="raw">')].decode()
    offset = int(re.search(rf'Name="{name}"[^>]*offset="(\d+)"', head).group(1))
    start = data.index(b"_", len(head)) + 1 + offset
    (count,) = struct.unpack_from("<Q", data, start)
    return list(struct.unpack_from(f"<{count // 8}d", data, start + 8))
