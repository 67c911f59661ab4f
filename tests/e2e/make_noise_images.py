"""Writes N unrelated random-noise PNGs (640x480): photos that no SfM can register together."""
import random
import struct
import sys
import zlib


def png(path, width, height, rng):
    rows = b"".join(b"\x00" + bytes(rng.getrandbits(8) for _ in range(width * 3)) for _ in range(height))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, 1)) + chunk(b"IEND", b""))


def main():
    out, count = sys.argv[1], int(sys.argv[2])
    rng = random.Random(7)
    for i in range(count):
        png(f"{out}/noise_{i:02d}.png", 640, 480, rng)


if __name__ == "__main__":
    main()
