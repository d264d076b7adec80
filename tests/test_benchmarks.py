"""Every benchmark runs: each on its tiny case (``--smoke``), in its own process as a user runs
it, printing its figures (positive and finite). LAMMPS is not needed: a LAMMPS benchmark runs
our side and notes that ``lmp`` is absent (with LAMMPS installed, both sides run)."""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import hopper_sim

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

# benchmark: (extra arguments, the keys of its JSON lines whose values must be positive numbers)
SMOKE = {
    "throughput": ([], ["particle_steps_per_s", "wall_time_s"]),
    "whole_run": ([], ["warm_up_s", "particle_steps_per_s", "wall_s"]),
    "thesis_cases": ([], ["particle_steps_per_s", "empty_time_s"]),
    "job_overhead": ([], ["compile_or_load_s", "import_s", "warm_s", "run_s", "process_s"]),
    "disk_vs_sphere": ([], ["wall_s", "fill_wall_s", "discharge_wall_s", "particle_steps_per_s",
                            "disk_over_sphere_wall"]),
    "locality": ([], ["alive"]),
    "shapes": ([], ["sphere_particle_steps_per_s", "disk_particle_steps_per_s", "sphere_over_disk"]),
    "plate_friction": ([], ["no_plates_particle_steps_per_cpu_s", "plates_particle_steps_per_cpu_s",
                            "no_plates_over_plates_cpu"]),
    "lammps_side_by_side": ([], ["particle_steps_per_s", "wall_time_s"]),
    "lammps_flowing": (["--workdir", "{tmp}"], ["particles", "particle_steps_per_s", "wall_s", "ke_end_J"]),
    "lammps_restitution": ([], ["ours_same_law", "ours_fitted"]),
}


def run(name, *args, cwd=None):
    env = dict(os.environ, PYTHONPATH=str(Path(hopper_sim.__file__).resolve().parents[1]))
    out = subprocess.run([sys.executable, str(BENCHMARKS / f"{name}.py"), *args], capture_output=True,
                         text=True, env=env, cwd=cwd, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def json_lines(text):
    rows = []
    for line in text.splitlines():
        if line.startswith("{"):
            rows.append(json.loads(line))
    return rows


def test_every_benchmark_has_a_smoke_test():
    scripts = {p.stem for p in BENCHMARKS.glob("*.py")} - {"common", "table"}
    assert scripts == set(SMOKE)


@pytest.mark.parametrize("name", sorted(SMOKE))
def test_a_benchmark_prints_its_figures_on_a_tiny_case(name, tmp_path):
    extra, keys = SMOKE[name]
    rows = json_lines(run(name, "--smoke", *(a.format(tmp=tmp_path) for a in extra), cwd=tmp_path))
    assert rows, f"{name} printed no JSON line"
    for key in keys:
        values = [r[key] for r in rows if key in r]
        assert values, f"{name}: no figure {key}"
        for v in values:
            assert isinstance(v, (int, float)) and not isinstance(v, bool), (name, key, v)
            assert math.isfinite(v) and v > 0, (name, key, v)
    if name.startswith("lammps") and not shutil.which("lmp"):  # ours only, and said so
        assert any(r.get("code") == "LAMMPS" and "not found" in r.get("note", "") for r in rows), name


def test_the_lammps_inputs_are_in_the_repository():
    inputs = BENCHMARKS / "lammps"
    for name in ("params.lmp", "in.hopper_bench", "in.hopper_prism"):
        assert (inputs / name).is_file(), name
    for script in BENCHMARKS.glob("*.py"):  # nothing read from outside the repository
        text = script.read_text()
        assert "../shared" not in text and "parents[2]" not in text, script.name


def test_the_table_maker_turns_saved_output_into_tables(tmp_path):
    (tmp_path / "shapes.jsonl").write_text('{"particles": 200, "sphere_over_disk": 2.5}\nnot json\n')
    out = run("table", str(tmp_path))
    assert "### shapes" in out and "| particles | sphere_over_disk |" in out and "| 200 | 2.5 |" in out
    assert "No saved benchmark output" in run("table", str(tmp_path / "none"))
