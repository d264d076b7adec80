"""MkDocs hook: the pages' generated parts, made at every build so that they cannot drift.

- ``<!-- generated: cli -->`` (docs/cli.md): ``hopper-sim --help`` and every subcommand's
  ``--help``, from the package's own argparse parser (``hopper_sim.cli.build_parser``).
- ``<!-- generated: scene-keys -->`` (docs/configuration.md): every key of the scene config with
  its type, default and description, from ``src/hopper_sim/scene/scene.schema.yaml``.
- ``<!-- generated: benchmarks -->`` (docs/performance.md): the tables ``benchmarks/table.py``
  builds from the benchmarks' saved output under ``results/benchmarks/``, or, where there is
  none, how to produce it.
- ``<!-- generated: calibration-plan -->`` (docs/calibration.md): the planned cost of the
  full-size sequential calibration (``config/thesis.yaml`` with
  ``config/calibrate_sequential.yaml``), run by run, from ``hopper_sim.campaign``'s cost model.
- ``<!-- generated: reference -->`` (docs/reference.md): the reports kept under
  ``docs/reference/<preset>/`` by the workflow's rule ``reference``.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _cli_help() -> str:
    from hopper_sim.cli import build_parser

    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal: fix it for a stable page
    try:
        parser = build_parser()
        parts = ["## hopper-sim\n", "```text\n" + parser.format_help().rstrip() + "\n```\n"]
        sub = next(a for a in parser._actions if a.dest == "command")
        for name, p in sub.choices.items():
            parts += [f"## hopper-sim {name}\n", "```text\n" + p.format_help().rstrip() + "\n```\n"]
    finally:
        if columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = columns
    return "\n".join(parts)


def _scene_keys() -> str:
    import yaml

    schema = yaml.safe_load((ROOT / "src/hopper_sim/scene/scene.schema.yaml").read_text())
    rows = ["| key | type | default | meaning |", "|---|---|---|---|"]

    def cell(text) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    def walk(props, prefix=""):
        for name, spec in props.items():
            key = prefix + name
            if spec.get("type") == "object" and "properties" in spec:
                walk(spec["properties"], key + ".")
                continue
            kind = spec.get("type", "enum: " + ", ".join(map(str, spec.get("enum", []))))
            kind = " or ".join(map(str, kind)) if isinstance(kind, list) else kind
            default = spec.get("default", "")
            rows.append(f"| `{key}` | {cell(kind)} | `{cell(default)}` | {cell(spec.get('description', ''))} |")

    walk(schema["properties"])
    return "\n".join(rows) + "\n"


def _benchmark_tables() -> str:
    spec = importlib.util.spec_from_file_location("bench_table", ROOT / "benchmarks" / "table.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.markdown(ROOT / "results" / "benchmarks")


def _calibration_plan() -> str:
    import yaml
    from snakemake.utils import update_config

    from hopper_sim import campaign

    cfg = yaml.safe_load((ROOT / "config" / "thesis.yaml").read_text())
    update_config(cfg, yaml.safe_load((ROOT / "config" / "calibrate_sequential.yaml").read_text()))
    cost = campaign.calibration_cost(cfg)
    rows = ["| run | case | observable | dt (s) | core-hours |", "|---|---|---|---|---|"]
    name = campaign.sequential_settings(cfg)["name"]

    def value(sc):
        for key in name.split("."):
            sc = sc[key]
        return sc

    scenes = [(f"round 0, `{name}` = {value(sc):g}", sc) for sc in campaign.sequential_round_files(cfg, 0).values()]
    scenes += [("check, at the estimate", sc) for sc in campaign._check_scenes(cfg)]
    for name, sc in scenes:
        h, frac = sc["hopper"], sc["time"].get("stop_after_fraction")
        seen = f"window to {frac:.0%} of the fill" if frac else "whole discharge"
        rows.append(f"| {name} | {h['angle']:g}° / {100 * h['opening']:g} cm | {seen} | "
                    f"{campaign.scene_dt(sc):.3g} | {campaign.measured_run_core_hours(sc):.2f} |")
    rows.append(f"\nPlanned: {cost['points']} points in at most {cost['rounds']} rounds, {cost['runs']} runs, "
                f"{cost['core_hours']:.1f} core-hours ({cost['core_hours_per_point']:.2f} a point, the check "
                f"{cost['check_core_hours']:.2f}); budget {cost['budget_core_hours']:g}; scheduling bound "
                f"{cost['scheduled_core_hours']:.1f}.")
    return "\n".join(rows) + "\n"


def _reference() -> str:
    from hopper_sim.reference_results import reference_page

    return reference_page(ROOT / "docs" / "reference")


GENERATORS = {"cli": _cli_help, "scene-keys": _scene_keys, "benchmarks": _benchmark_tables,
              "calibration-plan": _calibration_plan, "reference": _reference}


def on_page_markdown(markdown, page, config, files):
    for name, make in GENERATORS.items():
        marker = f"<!-- generated: {name} -->"
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown
