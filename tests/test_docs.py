"""The documentation: a short README, code citations that resolve, generated pages, split locks."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CITED = re.compile(r"docs/([\w./-]+?\.md)(?:#([\w-]+))?")


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _anchors(page: Path) -> set[str]:
    text = page.read_text()
    ids = set(re.findall(r"\{#([\w-]+)\}", text))
    for heading in re.findall(r"^#+ (.+?)\s*(?:\{#[\w-]+\})?$", text, flags=re.M):
        ids.add(re.sub(r"[^\w\s-]", "", heading.lower()).strip().replace(" ", "-"))
    return ids


def test_readme_is_short():
    assert len((REPO / "README.md").read_text().splitlines()) <= 200


def test_code_cites_docs_sections_that_exist():
    cited = []
    for folder in ("src", "workflow", "config", "tests", "benchmarks", ".ci"):
        for f in (REPO / folder).rglob("*"):
            if f.is_file() and f.suffix in (".py", ".yaml", ".smk", ".md", ".sh", "") and f != Path(__file__):
                cited += [(f, page, anchor) for page, anchor in CITED.findall(f.read_text(errors="ignore"))]
    assert cited
    for f, page, anchor in cited:
        target = REPO / "docs" / page
        assert target.is_file(), f"{f.relative_to(REPO)} cites docs/{page}, which does not exist"
        if anchor:
            assert anchor in _anchors(target), f"{f.relative_to(REPO)} cites docs/{page}#{anchor}: no such section"


def test_no_spec_section_numbers_in_the_code():
    for f in (REPO / "src").rglob("*.py"):
        assert not re.search(r"\bSPEC\b", f.read_text()), f"{f.relative_to(REPO)} cites SPEC"


def test_cli_page_is_every_subcommands_help():
    hook = _module(REPO / "docs" / "hooks" / "generated.py", "docs_generated")
    page = hook._cli_help()
    from hopper_sim.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"usage: hopper-sim {name}" in page
    assert "<!-- generated: cli -->" in (REPO / "docs" / "cli.md").read_text()


def test_scene_keys_page_lists_every_schema_key():
    hook = _module(REPO / "docs" / "hooks" / "generated.py", "docs_generated")
    table = hook._scene_keys()
    for key in ("`hopper.angle`", "`jam.tap_speed`", "`plates.wedge`", "`time.safety`", "`seed`"):
        assert key in table


def test_benchmark_tables_come_from_saved_output(tmp_path):
    table = _module(REPO / "benchmarks" / "table.py", "bench_table")
    assert "No saved benchmark output" in table.markdown(tmp_path)
    (tmp_path / "shapes.jsonl").write_text('warming up\n{"particles": 8750, "ratio": 1.5, "list": [1]}\n')
    out = table.markdown(tmp_path)
    assert "| particles | ratio |" in out and "| 8750 | 1.5 |" in out and "list" not in out


@pytest.mark.parametrize("tool", ["pytest", "ase", "ovito", "pyside6-essentials", "shiboken6", "mkdocs"])
def test_run_lock_has_no_test_or_docs_tools(tool):
    names = {re.sub(r"[-_.]+", "-", line.split("==")[0]).lower()
             for line in (REPO / "requirements.lock").read_text().splitlines() if "==" in line}
    assert "snakemake" in names and "snakemake-executor-plugin-slurm" in names
    assert tool not in names


def test_version_has_one_source():
    text = (REPO / "pyproject.toml").read_text()
    assert 'dynamic = ["version"]' in text and 'version = {attr = "hopper_sim.__version__"}' in text
    from hopper_sim import __version__

    assert re.search(rf"^## \[{re.escape(__version__)}\]", (REPO / "CHANGELOG.md").read_text(), flags=re.M)


def test_reference_results_keep_the_report_whole_and_the_page_links_into_them(tmp_path):
    from hopper_sim.reference_results import keep_reference, reference_page

    root = tmp_path / "results" / "p"
    (root / "figures").mkdir(parents=True)
    (root / "tables").mkdir()
    (root / "figures" / "a.png").write_bytes(b"\x89PNG a")
    (root / "figures" / "a.pdf").write_bytes(b"%PDF not kept")
    (root / "tables" / "runs.csv").write_text("x\n1\n")
    (root / "report.md").write_text("# Report\n\n![a](figures/a.png)\n\n[Movie](figures/m.mp4) (MP4)\n")
    out = tmp_path / "docs" / "reference" / "p"
    meta = keep_reference(root / "report.md", out, "p", "snakemake -j2 reference --configfile p.yaml", "f1", "f2")
    assert meta["figures"] == ["figures/a.png"] and meta["tables"] == ["runs.csv"]
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == [
        "figures/a.png", "reference.yaml", "report.md", "tables/runs.csv"]
    text = (out / "report.md").read_text()
    assert "](figures/m.mp4)" not in text and "Movie (`" in text and "not kept here" in text
    assert not list(out.parent.glob("*.part")) and not list(out.parent.glob("*.old"))
    page = reference_page(out.parent)
    assert "## Preset `p`" in page and "## Report" in page and "![a](reference/p/figures/a.png)" in page
    assert "[runs.csv](reference/p/tables/runs.csv)" in page and "snakemake -j2 reference" in page
    # a report that links a figure that is not there is refused, and the kept folder stays as it was
    (root / "report.md").write_text("![b](figures/b.png)\n")
    with pytest.raises(FileNotFoundError, match="figures/b.png"):
        keep_reference(root / "report.md", out, "p", "c", "f1", "f2")
    assert "![a](figures/a.png)" in (out / "report.md").read_text()
    assert "No reference results" in reference_page(tmp_path / "none")
