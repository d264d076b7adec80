"""A preset's report kept as reference results under docs/reference/<preset>/ (rule
``reference``), so that a reader can review a study without running it; and the docs page that
shows them (docs/hooks/generated.py).

What is kept: report.md, every table (CSV) and every figure the report shows as PNG, and
``reference.yaml``: the preset, the command that remade them, the commit and the code
fingerprints. Not kept: the run files and the movie (too large for a repository; the report's
link to the movie names its path under results/ instead).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import yaml

FIGURE_LINK = re.compile(r"\]\((figures/[^)\s]+)\)")  # a link or an image into figures/
KEPT_FIGURE = (".png",)


def keep_reference(report, out, preset, command, physics_code, analysis_code) -> dict:
    """Copy the report at ``report`` (results/<preset>/report.md) with its tables and PNG
    figures into the folder ``out``, written whole or not at all (a sibling folder renamed into
    place), with ``reference.yaml``. Returns that metadata."""
    report, out = Path(report), Path(out)
    root = report.parent
    text = report.read_text()
    figures = sorted(set(FIGURE_LINK.findall(text)))
    missing = [f for f in figures if f.endswith(KEPT_FIGURE) and not (root / f).is_file()]
    if missing:
        raise FileNotFoundError(f"{report}: links {missing[0]}, which is not there; remake the report first")
    for f in figures:
        if not f.endswith(KEPT_FIGURE):  # the movie: its link becomes the file it would be
            text = re.sub(rf"\[([^\]]*)\]\({re.escape(f)}\)", rf"\1 (`{root.as_posix()}/{f}`, not kept here)", text)
    part = out.with_name(out.name + ".part")
    shutil.rmtree(part, ignore_errors=True)
    (part / "figures").mkdir(parents=True)
    (part / "tables").mkdir()
    for f in figures:
        if f.endswith(KEPT_FIGURE):
            shutil.copy2(root / f, part / f)
    for table in sorted((root / "tables").glob("*.csv")):
        shutil.copy2(table, part / "tables" / table.name)
    (part / "report.md").write_text(text)
    from .io.netcdf import LOADED_COMMIT  # the commit a run file records, +dirty with local edits

    meta = dict(preset=preset, command=command, commit=LOADED_COMMIT, physics_code=physics_code,
                analysis_code=analysis_code, figures=[f for f in figures if f.endswith(KEPT_FIGURE)],
                tables=sorted(p.name for p in (part / "tables").glob("*.csv")))
    (part / "reference.yaml").write_text(
        "# Written by the workflow's rule reference, never by hand; remade by the command below.\n"
        + yaml.safe_dump(meta, sort_keys=False, width=100))
    if out.exists():
        old = out.with_name(out.name + ".old")
        shutil.rmtree(old, ignore_errors=True)
        out.rename(old)
        part.rename(out)
        shutil.rmtree(old)
    else:
        part.rename(out)
    return meta


def reference_page(folder) -> str:
    """Markdown of every kept preset under ``folder`` (docs/reference): its metadata, then its
    report with headings one level down and links into its folder."""
    folder = Path(folder)
    kept = sorted(p.parent for p in folder.glob("*/reference.yaml"))
    if not kept:
        return ("No reference results are kept yet. Make them with `snakemake -j2 reference "
                "--configfile config/thesis.yaml` (after the preset's campaign).\n")
    parts = []
    for d in kept:
        meta = yaml.safe_load((d / "reference.yaml").read_text())
        rel = d.relative_to(folder.parent).as_posix()
        body = (d / "report.md").read_text()
        body = re.sub(r"^(#+) ", r"#\1 ", body, flags=re.M)
        body = re.sub(r"\]\((figures|tables)/", rf"]({rel}/\1/", body)
        parts.append(f"## Preset `{meta['preset']}`\n\n"
                     f"Made at commit `{meta['commit']}` (physics code `{meta['physics_code']}`, analysis "
                     f"code `{meta['analysis_code']}`) by `{meta['command']}`. Tables: "
                     + ", ".join(f"[{t}]({rel}/tables/{t})" for t in meta["tables"]) + ".\n\n" + body)
    return "\n\n".join(parts)
