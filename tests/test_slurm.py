"""The SLURM profile: only simulations are cluster jobs, and the account and partition come from
the environment without replacing the profile's default resources. (.ci/slurm_test.sh runs a
micro campaign on a real one-node Slurm.)"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MICRO = ROOT / "tests" / "data" / "micro.yaml"
PROFILE = ROOT / "profiles" / "slurm"

# The rules whose jobs are integrations, worth a queue wait; every other rule must be local.
SIMULATIONS = {"simulate", "verify_collisions", "verify_discharge_run", "verify_plate_run",
               "verify_stability_case"}

# Snakemake's own Workflow.is_local, asked as it is under a cluster executor (local_exec False:
# the plugin is not loaded here). Run in a subprocess: the API changes directory and logging.
IS_LOCAL = """
import json, sys
from pathlib import Path
from snakemake.api import SnakemakeApi
from snakemake.settings.types import ConfigSettings, OutputSettings, ResourceSettings
from snakemake.workflow import Workflow

Workflow.local_exec = property(lambda self: False)
snakefile, configfile, workdir = sys.argv[1:]
with SnakemakeApi(OutputSettings(quiet={"all"})) as api:
    wf = api.workflow(ResourceSettings(), ConfigSettings(configfiles=[Path(configfile)]),
                      snakefile=Path(snakefile), workdir=Path(workdir))._workflow
    print("IS_LOCAL", json.dumps({r.name: wf.is_local(r) for r in wf.rules}))
"""


def test_only_simulations_are_cluster_jobs(tmp_path):
    res = subprocess.run([sys.executable, "-c", IS_LOCAL, str(ROOT / "Snakefile"), str(MICRO), str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    local = json.loads(res.stdout.split("IS_LOCAL", 1)[1])
    assert SIMULATIONS <= set(local) and len(local) > len(SIMULATIONS) + 20
    remote = {name for name, is_local in local.items() if not is_local}
    assert remote == SIMULATIONS, (
        f"cluster jobs that are not simulations: {sorted(remote - SIMULATIONS)} (add them to the "
        f"Snakefile's localrules); simulations run locally: {sorted(SIMULATIONS - remote)}")


def dry_run(tmp_path, env):
    import os

    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(tmp_path),
           "-n", "--profile", str(PROFILE), "--configfile", str(MICRO)]
    environ = {k: v for k, v in os.environ.items() if k not in ("SLURM_ACCOUNT", "SLURM_PARTITION")}
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env={**environ, **env})
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return re.findall(r"^\s*resources: (.*)$", res.stdout, re.M)


@pytest.mark.parametrize("env", [{}, {"SLURM_ACCOUNT": "proj_42", "SLURM_PARTITION": "short"},
                                 {"SLURM_ACCOUNT": "123456"}])
def test_account_and_partition_from_the_environment_keep_the_default_resources(tmp_path, env):
    lines = dry_run(tmp_path, env)
    assert len(lines) > 10
    for line in lines:
        res = dict(kv.split("=", 1) for kv in line.split(", "))
        assert int(res["mem_mb"]) >= 1000 and int(res["runtime"]) > 0  # never dropped
        assert res.get("slurm_account") == env.get("SLURM_ACCOUNT")
        assert res.get("slurm_partition") == env.get("SLURM_PARTITION")
    # The rules without their own resources get the profile's defaults, not Snakemake's.
    assert any("mem_mb=2000" in line and "runtime=30" in line for line in lines)
