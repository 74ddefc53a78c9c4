"""What ``xar validate`` costs on each shipped manifest: its time and peak memory.

    .venv/bin/python benchmarks/validate.py [MANIFEST ...]   (default: experiments/*.yaml)

Each manifest is validated (``load_manifest``, what ``xar validate`` runs) in a fresh
interpreter, so that its imports count as they do for a user and one manifest's memory is not
another's: the first call's seconds (imports included), a later call's (imports done),
tracemalloc's peak during a call between them (what validating allocates, imports done; not
timed, as tracing slows every allocation) and the process's ``ru_maxrss`` after all three
(everything, the interpreter and the libraries included). The
manifest limits of issue 27 (config.py's "what a manifest may make a run allocate") are
checks on numbers: they should cost nothing here.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: run in the child: one manifest, measured, as a line of JSON
_CHILD = """
import json, resource, sys, time, tracemalloc
from xar_pipeline.run import load_manifest
path = sys.argv[1]
started = time.perf_counter()
load_manifest(path)
first = time.perf_counter() - started
tracemalloc.start()  # not while timing: tracing slows every allocation
load_manifest(path)
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
started = time.perf_counter()
load_manifest(path)
again = time.perf_counter() - started
print(json.dumps({"first_s": first, "again_s": again, "tracemalloc_peak": peak,
                  "ru_maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def measure(path: Path) -> dict:
    """One manifest's figures, from a fresh interpreter."""
    done = subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True,
                          text=True, check=True, cwd=ROOT, timeout=600)
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("manifests", nargs="*", type=Path,
                        default=sorted((ROOT / "experiments").glob("*.yaml")))
    args = parser.parse_args()
    print(f"{'manifest':28} {'first s':>8} {'again s':>8} {'tracemalloc peak':>17} "
          f"{'ru_maxrss':>10}")
    for path in args.manifests:
        found = measure(path)
        print(f"{path.name:28} {found['first_s']:8.3f} {found['again_s']:8.3f} "
              f"{found['tracemalloc_peak'] / 1024:13,.0f} KiB "
              f"{found['ru_maxrss_kib'] / 1024:6.0f} MiB", flush=True)


if __name__ == "__main__":
    main()
