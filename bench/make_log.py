#!/usr/bin/env python3
"""Write a large Bluehill-style pump log for the reading benchmark (bench/compare.sh).

usage: make_log.py OUT.csv ROWS

The rows follow a pump-like stroke pattern (ramp down and up in Extension, a load that
grows with compression, a tank pressure that climbs) with every cell quoted, as Bluehill 2
writes them; the header carries Bluehill's "General :" metadata and a units row.
"""
import math
import sys

out, rows = sys.argv[1], int(sys.argv[2])
with open(out, "w", newline="") as f:
    f.write('General : Start Date,"15/12/2026 9:00 AM"\r\n')
    f.write('General : Test,"bench (pump on the tensile tester)"\r\n\r\n')
    f.write('"Time","Extension","Load","Tank pressure"\r\n')
    f.write('"(s)","(mm)","(N)","(kPa)"\r\n')
    lines = []
    for i in range(rows):
        t = i * 0.001
        phase = math.fmod(t * 0.5, 1.0)
        ext = -60.0 * (1.0 - abs(2.0 * phase - 1.0)) + 0.0007 * math.sin(i * 0.7)
        load = 40.0 + 300.0 * (-ext / 60.0) ** 3 + 0.02 * math.cos(i * 1.3)
        p = 100.0 + 0.0004 * i
        lines.append(f'"{t:.4f}","{ext:.5f}","{load:.4f}","{p:.3f}"\r\n')
        if len(lines) == 65536:
            f.write("".join(lines))
            lines.clear()
    f.write("".join(lines))
