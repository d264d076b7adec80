"""The benchmarks' figures as Markdown tables, built from their own saved output.

    mkdir -p results/benchmarks
    python benchmarks/shapes.py > results/benchmarks/shapes.jsonl
    python benchmarks/table.py [results/benchmarks]

Every benchmark here prints one JSON object a line (beside a table for people). Saved as
``results/benchmarks/NAME.jsonl``, each file becomes one section: a row per JSON line, a column
per key whose value is a number, a string or a boolean (lists and objects are left out); lines
with different keys go to separate tables. Lines that are not JSON objects are skipped. The
docs' Performance page includes this output at every build (docs/hooks/generated.py), so its
figures are always those of the files there and nothing else.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HOW = ("No saved benchmark output in `results/benchmarks/`. Run a benchmark with its output "
       "saved there, e.g. `mkdir -p results/benchmarks && python benchmarks/shapes.py > "
       "results/benchmarks/shapes.jsonl`, then rebuild the docs (`make docs`) or print the "
       "tables with `python benchmarks/table.py`.\n")


def records(path: Path) -> list[dict]:
    out = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line.startswith("{"):
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict):
            out.append({k: v for k, v in row.items() if isinstance(v, (int, float, str, bool)) or v is None})
    return out


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v).replace("|", "\\|")


def tables(rows: list[dict]) -> str:
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r), []).append(r)
    parts = []
    for keys, group in groups.items():
        if not keys:
            continue
        lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        lines += ["| " + " | ".join(_cell(r[k]) for k in keys) + " |" for r in group]
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def markdown(folder: Path) -> str:
    files = sorted(Path(folder).glob("*.jsonl")) if Path(folder).is_dir() else []
    sections = []
    for f in files:
        body = tables(records(f))
        if body:
            sections.append(f"### {f.stem}\n\nFrom `{f.name}` (`python benchmarks/{f.stem}.py`, its output "
                            f"saved there).\n\n{body}")
    return "\n".join(sections) if sections else HOW


def main(argv=None):
    args = sys.argv[1:] if argv is None else argv
    print(markdown(Path(args[0] if args else "results/benchmarks")), end="")


if __name__ == "__main__":
    main()
