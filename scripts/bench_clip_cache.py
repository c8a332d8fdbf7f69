"""What the disk cache of authored clips saves (``motion.clip_cache``): per library motion, the clip
solved by the IK against the same clip read back from the cache, in one process, into a fresh
temporary cache folder (the per-process cache bypassed).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_clip_cache.py sit_and_squat wipe_whiteboard

Prints one JSON object: seconds to author, seconds to read, their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motions", nargs="+")
    args = parser.parse_args()
    os.environ["CONTACTMIMIC_CLIP_CACHE"] = tempfile.mkdtemp(prefix="clip_cache_bench_")
    from contactmimic.errors import ConfigError
    from contactmimic.motion.clip_cache import source_digest
    from contactmimic.motion.library import MOTIONS, library_clip

    unknown = [m for m in args.motions if m not in MOTIONS]
    if unknown:
        raise SystemExit(f"bench_clip_cache: unknown motions {unknown}; choose from {sorted(MOTIONS)}.")
    source_digest()  # hashed once per process; not part of either side
    out = {}
    for name in args.motions:
        try:
            start = time.perf_counter()
            library_clip.__wrapped__(name)
            authored = time.perf_counter() - start
            start = time.perf_counter()
            library_clip.__wrapped__(name)
            read = time.perf_counter() - start
        except ConfigError as error:
            raise SystemExit(f"bench_clip_cache: {error}") from None
        out[name] = {"authored_s": round(authored, 3), "read_s": round(read, 4), "ratio": round(authored / read, 1)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
