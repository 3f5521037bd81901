#!/usr/bin/env python3
"""Packs OpenCV's 32768 x 10 colour-names table (color-names-10d.csv.gz, beside this
script: OpenCV's ColorNames table as CSV) into color_names_10d.bin: a little-endian f32
scale, then 327,680 little-endian i16 values, row-major, value = i16 * scale. Max abs
quantisation error: scale / 2.

Usage (in this folder): python3 make_color_names.py color-names-10d.csv.gz
"""
import gzip, struct, sys

rows = []
opener = gzip.open if sys.argv[1].endswith('.gz') else open
with opener(sys.argv[1], 'rt') as f:
    for line in f:
        if line.startswith('#') or not line.strip():
            continue
        rows.append([float(x) for x in line.split(',')])
assert len(rows) == 32768 and all(len(r) == 10 for r in rows)
peak = max(abs(v) for r in rows for v in r)
scale = peak / 32767.0
out = bytearray(struct.pack('<f', scale))
for r in rows:
    for v in r:
        out += struct.pack('<h', int(round(v / scale)))
open('color_names_10d.bin', 'wb').write(out)
err = max(abs(v - int(round(v / scale)) * scale) for r in rows for v in r)
print(f"scale={scale:.3e} peak={peak} max_err={err:.2e} bytes={len(out)}")
