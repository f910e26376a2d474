"""Write a BVH with every Nth frame of another (its frame time N times
longer): a crude key reduction, the B of the README's A/B comparison.

    python scripts/reduce_bvh.py assets/models/01_01.bvh 6 assets/models/01_01_every6.bvh
"""
from __future__ import annotations

import sys


def reduce_bvh(source: str, every: int, out: str) -> int:
    """Keep frames 0, every, 2 * every, ... of ``source``; returns how many."""
    with open(source) as handle:
        lines = handle.read().splitlines()
    motion = lines.index("MOTION")
    frame_time = float(lines[motion + 2].split(":")[1])
    frames = [line for line in lines[motion + 3:] if line.strip()][::every]
    head = lines[:motion + 1] + [f"Frames: {len(frames)}", f"Frame Time: {frame_time * every:.7f}"]
    with open(out, "w") as handle:
        handle.write("\n".join(head + frames) + "\n")
    return len(frames)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: python scripts/reduce_bvh.py SOURCE.bvh N OUT.bvh")
    print(reduce_bvh(sys.argv[1], int(sys.argv[2]), sys.argv[3]), "frames")
