#!/usr/bin/env python3
"""Rewrites an OpenVDB file's float grids with another codec: zip (zlib) or none.

python3-openvdb (pyopenvdb) writes blosc only and has no setting for it, so the reader's zip
and uncompressed paths had no file to read. This script parses an OpenVDB 10 file (format
version 224) written by OpenVDB, and writes it back byte for byte except for each grid's
compression flags and each compressed value block: the blosc block becomes a zlib block
(OpenVDB's zipToStream: the byte count, negative for a block stored raw where zlib would not
shrink it, then the bytes) or the raw values (no count). Grid offsets are recomputed. The
per-block metadata byte, inactive values and selection masks are kept as they are; the
grid's delayed-load record (each leaf's compressed size) is dropped.

Usage: recompress_vdb.py IN.vdb OUT.vdb zip|none
Made with it: cloud_zip.vdb and cloud_none.vdb from cloud.vdb (make_vdb.py).
Blosc is read through ctypes from libblosc.so.1, which OpenVDB itself links."""

import ctypes
import struct
import sys
import zlib

COMPRESS_ZIP = 0x1
COMPRESS_ACTIVE_MASK = 0x2
COMPRESS_BLOSC = 0x4

_blosc = ctypes.CDLL("libblosc.so.1")


def unblosc(data, nbytes):
    out = ctypes.create_string_buffer(nbytes)
    n = _blosc.blosc_decompress(data, out, ctypes.c_size_t(nbytes))
    if n != nbytes:
        raise ValueError(f"blosc: {n} bytes, expected {nbytes}")
    return out.raw


class Reader:
    def __init__(self, data):
        self.data = data
        self.pos = 0

    def take(self, n):
        b = self.data[self.pos:self.pos + n]
        if len(b) != n:
            raise ValueError(f"short read at {self.pos}")
        self.pos += n
        return b

    def u8(self):
        return self.take(1)[0]

    def u32(self):
        return struct.unpack("<I", self.take(4))[0]

    def i64(self):
        return struct.unpack("<q", self.take(8))[0]

    def u64(self):
        return struct.unpack("<Q", self.take(8))[0]

    def name(self):
        return self.take(self.u32())


def copy_name(r, out):
    n = r.u32()
    out += struct.pack("<I", n) + r.take(n)


def copy_metadata(r, out, drop=()):
    """A metadata map, verbatim but for entries of the types in `drop`; returns the entries'
    raw values by name."""
    count = r.u32()
    entries = []
    values = {}
    for _ in range(count):
        name = r.name()
        kind = r.name()
        value = r.take(r.u32())
        values[name] = (kind, value)
        if kind not in drop:
            entries.append((name, kind, value))
    out += struct.pack("<I", len(entries))
    for name, kind, value in entries:
        out += struct.pack("<I", len(name)) + name + struct.pack("<I", len(kind)) + kind
        out += struct.pack("<I", len(value)) + value
    return values


def popcount(mask_bytes):
    return sum(bin(b).count("1") for b in mask_bytes)


class Recompressor:
    def __init__(self, codec, value_size):
        self.codec = codec
        self.value_size = value_size
        self.stats = {"blocks": 0, "zipped": 0, "raw": 0}

    def values(self, r, out, count, value_mask, flags):
        """One readCompressedValues record: metadata byte, inactive values, selection mask,
        then the values, re-encoded."""
        meta = r.u8()
        out.append(meta)
        if meta in (2, 4, 5):
            out += r.take(self.value_size)
            if meta == 5:
                out += r.take(self.value_size)
        if meta in (3, 4, 5):
            out += r.take(count // 8)
        if flags & COMPRESS_ACTIVE_MASK and meta != 6:
            count = popcount(value_mask)
        # A float block always has its byte count, even with no values to store (OpenVDB's
        # half writer writes nothing then; half grids are refused above).
        nbytes = count * self.value_size
        size = r.i64()
        raw = r.take(-size) if size <= 0 else unblosc(r.take(size), nbytes)
        if len(raw) != nbytes:
            raise ValueError(f"block of {len(raw)} bytes, expected {nbytes}")
        self.stats["blocks"] += 1
        if self.codec == "none":
            out += raw
            return
        zipped = zlib.compress(raw)
        if len(zipped) < len(raw):
            out += struct.pack("<q", len(zipped)) + zipped
            self.stats["zipped"] += 1
        else:
            out += struct.pack("<q", -len(raw)) + raw
            self.stats["raw"] += 1


def recompress(data, codec):
    r = Reader(data)
    out = bytearray()
    out += r.take(8)  # magic
    version = r.u32()
    if version < 224:
        raise ValueError(f"file format {version}: written for 224 (OpenVDB 10)")
    out += struct.pack("<I", version)
    out += r.take(8)  # library major, minor
    has_offsets = r.u8()
    out.append(has_offsets)
    out += r.take(36)  # uuid
    copy_metadata(r, out)
    grids = r.u32()
    out += struct.pack("<I", grids)
    new_flags = (COMPRESS_ZIP if codec == "zip" else 0)
    for _ in range(grids):
        copy_name(r, out)  # grid name
        grid_type = r.name()
        out += struct.pack("<I", len(grid_type)) + grid_type
        copy_name(r, out)  # instance parent
        grid_pos, block_pos, end_pos = r.u64(), r.u64(), r.u64()
        if r.pos != grid_pos:
            raise ValueError(f"grid at {grid_pos}, not after its descriptor ({r.pos})")
        offsets_at = len(out)
        out += bytes(24)
        grid_start = len(out)
        flags = r.u32()
        if not flags & COMPRESS_BLOSC:
            raise ValueError(f"grid compression {flags:#x} is not blosc")
        out += struct.pack("<I", new_flags | (flags & COMPRESS_ACTIVE_MASK))
        # OpenVDB's delayed-load record holds each leaf's compressed size, which a new codec
        # changes: it is left out, and OpenVDB reads the leaves in order instead.
        meta = copy_metadata(r, out, drop=(b"__delayedload",))
        half = meta.get(b"is_saved_as_half_float", (b"bool", b"\0"))[1] != b"\0"
        if not grid_type.startswith(b"Tree_float_5_4_3") or half:
            raise ValueError(f"{grid_type!r} (half: {half}): only float grids")
        rc = Recompressor(codec, 4)
        transform = r.name()
        out += struct.pack("<I", len(transform)) + transform
        out += r.take({b"UniformScaleMap": 120, b"UniformScaleTranslateMap": 144,
                       b"ScaleTranslateMap": 144}[transform])
        out += r.take(4)  # buffer count
        out += r.take(4)  # background
        tiles = r.u32()
        children = r.u32()
        out += struct.pack("<II", tiles, children)
        out += r.take(tiles * (12 + 4 + 1))
        leaves = []
        for _ in range(children):
            out += r.take(12)  # origin
            child5 = r.take(4096)
            value5 = r.take(4096)
            out += child5 + value5
            rc.values(r, out, 32768, value5, flags)
            for i5 in range(32768):
                if not child5[i5 // 8] >> (i5 % 8) & 1:
                    continue
                child4 = r.take(512)
                value4 = r.take(512)
                out += child4 + value4
                rc.values(r, out, 4096, value4, flags)
                for i4 in range(4096):
                    if child4[i4 // 8] >> (i4 % 8) & 1:
                        out += r.take(64)  # leaf value mask (topology)
                        leaves.append(None)
        if r.pos != block_pos:
            raise ValueError(f"topology ends at {r.pos}, the buffers start at {block_pos}")
        block_start = len(out)
        for _ in leaves:
            mask = r.take(64)
            out += mask
            rc.values(r, out, 512, mask, flags)
        if r.pos != end_pos:
            raise ValueError(f"grid ends at {r.pos}, its descriptor says {end_pos}")
        struct.pack_into("<QQQ", out, offsets_at, grid_start, block_start, len(out))
        print(f"{grid_type.decode()}: {len(leaves)} leaves, {rc.stats}", file=sys.stderr)
    if r.pos != len(data):
        raise ValueError(f"{len(data) - r.pos} bytes after the last grid")
    return bytes(out)


def main():
    src, dst, codec = sys.argv[1:4]
    if codec not in ("zip", "none"):
        raise SystemExit("codec: zip or none")
    with open(src, "rb") as f:
        data = f.read()
    with open(dst, "wb") as f:
        f.write(recompress(data, codec))


if __name__ == "__main__":
    main()
