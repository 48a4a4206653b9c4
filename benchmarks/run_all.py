"""Run every `benchmarks/bench_*.py` module, print its results and write results/latest.json.

Benchmarks report, they do not gate: a missed target is printed as MISSED and the exit
status stays 0; it is 1 only when a benchmark module fails to run.
Usage: `python benchmarks/run_all.py [SUBSTRING ...]` (only modules whose name contains one).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time
import traceback
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results" / "latest.json"


def discover(only: list[str]) -> list[str]:
    """Module names of the benchmark files, sorted; filtered by substrings if given."""
    stems = sorted(p.stem for p in HERE.glob("bench_*.py"))
    if only:
        stems = [s for s in stems if any(o in s for o in only)]
    return [f"benchmarks.{s}" for s in stems]


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    import numba
    import numpy
    import scipy

    return {
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
    }


def summary(results: list[dict[str, Any]], errors: list[dict[str, str]]) -> str:
    """A table of every benchmark's gated value against its target."""
    from benchmarks.common import format_value

    rows = [("benchmark", "value", "target", "status")]
    for r in results:
        value = format_value(r.get(r["metric"]))
        rows.append((r["name"], value, r["target"], "ok" if r["pass"] else "MISSED"))
    rows += [(e["module"], "-", "-", "ERROR") for e in errors]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks; 0 unless a module raised."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", help="run only modules whose name contains one")
    args = parser.parse_args(argv)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from benchmarks.common import format_line

    started = datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    load_before = os.getloadavg()
    results: list[dict[str, Any]] = []
    errors: list[dict[str, str]] = []
    t0 = time.perf_counter()
    for name in discover(args.only):
        print(f"== {name}", flush=True)
        try:
            module = importlib.import_module(name)
            module_results = module.run()
        except Exception as exc:
            traceback.print_exc()
            print(f"{name} ERROR {type(exc).__name__}: {exc}", flush=True)
            errors.append({"module": name, "error": f"{type(exc).__name__}: {exc}"})
            continue
        for r in module_results:
            print(format_line(r), flush=True)
        results += [{"module": name, **r} for r in module_results]
    elapsed = time.perf_counter() - t0
    missed = [r["name"] for r in results if not r["pass"]]
    print()
    print(summary(results, errors))
    print()
    if missed:
        print(f"MISSED {len(missed)} target(s): {', '.join(missed)}")
    else:
        print(f"all {len(results)} targets met")
    doc = {
        "started_at": started,
        "elapsed_s": round(elapsed, 1),
        "machine": machine(),
        "loadavg_before": load_before,
        "loadavg_after": os.getloadavg(),
        "results": results,
        "missed": missed,
        "errors": errors,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
