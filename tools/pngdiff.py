#!/usr/bin/env python3
"""Pixel comparison of two renderings of the same SVG: decodes 8-bit RGB/RGBA PNGs (pure Python),
composites on white, resizes nothing (both must have the same size) and reports the fraction of
pixels whose channels differ by more than a threshold, and the mean absolute difference."""
import sys, zlib, struct

def decode(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w = 8, b"", None
    while pos < len(data):
        n, typ = struct.unpack(">I4s", data[pos:pos + 8]); body = data[pos + 8:pos + 8 + n]; pos += 12 + n
        if typ == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype in (2, 6), (path, depth, ctype)
            bpp = 3 if ctype == 2 else 4
        elif typ == b"IDAT":
            idat += body
    raw = zlib.decompress(idat); stride = w * bpp; out = bytearray(); prev = bytearray(stride); i = 0
    for _ in range(h):
        f = raw[i]; line = bytearray(raw[i + 1:i + 1 + stride]); i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0; b = prev[x]; c = prev[x - bpp] if x >= bpp else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c; pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line; prev = line
    px = []
    for k in range(0, len(out), bpp):
        r, g, b = out[k], out[k + 1], out[k + 2]; al = out[k + 3] if bpp == 4 else 255
        px.append(tuple((ch * al + 255 * (255 - al)) // 255 for ch in (r, g, b)))
    return w, h, px

(w1, h1, a), (w2, h2, b) = decode(sys.argv[1]), decode(sys.argv[2])
thr = int(sys.argv[3]) if len(sys.argv) > 3 else 64
if (w1, h1) != (w2, h2):
    print(f"size differs: {w1}x{h1} vs {w2}x{h2}"); sys.exit(2)
diff = sum(1 for p, q in zip(a, b) if max(abs(x - y) for x, y in zip(p, q)) > thr)
mad = sum(abs(x - y) for p, q in zip(a, b) for x, y in zip(p, q)) / (3 * len(a))
print(f"{w1}x{h1}: {100 * diff / len(a):.2f} % of pixels differ by more than {thr}/255, mean abs diff {mad:.2f}/255")
