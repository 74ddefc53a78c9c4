"""Whether two run folders hold the same results: every value of ``results.json`` alike but
what depends on the machine and the moment (stage timings, package versions, seconds spent).

    .venv/bin/python benchmarks/compare_runs.py RUN_A RUN_B [RUN_A2 RUN_B2 ...]

Prints each difference as ``path: a != b`` (path in JSON terms, e.g.
``scenarios[2].scenes[4].importance``) and exits with 1 when any pair differs. Floats are
compared exactly: a refactor that changes the arithmetic shows here. Used to show that a
change of structure leaves every manifest's results as they were.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Iterator

#: keys whose values are measured, not computed: left out at any depth
MEASURED = {"timings", "versions", "seconds", "seconds_checking"}


def differences(a: Any, b: Any, path: str = "") -> Iterator[str]:
    """Every place where ``a`` and ``b`` differ, as ``path: a != b``."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key in MEASURED:
                continue
            where = f"{path}.{key}" if path else key
            if key not in a or key not in b:
                yield f"{where}: only in {'the second' if key not in a else 'the first'}"
            else:
                yield from differences(a[key], b[key], where)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{path}: {len(a)} items != {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b)):
            yield from differences(x, y, f"{path}[{i}]")
    elif a != b or type(a) is not type(b):
        yield f"{path}: {a!r} != {b!r}"


def compare(first: Path, second: Path) -> list[str]:
    results = [json.loads((folder / "results.json").read_text()) for folder in (first, second)]
    return list(differences(*results))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="pairs of run folders")
    args = parser.parse_args()
    if len(args.folders) % 2:
        parser.error("give run folders in pairs: RUN_A RUN_B [RUN_A2 RUN_B2 ...]")
    differing = 0
    for first, second in zip(args.folders[::2], args.folders[1::2]):
        found = compare(first, second)
        print(f"{first} vs {second}: {'identical' if not found else f'{len(found)} differences'}")
        for line in found[:50]:
            print(f"  {line}")
        differing += bool(found)
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
