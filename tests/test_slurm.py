"""The SLURM profile: the account and partition come from the environment without replacing the
profile's default resources."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MICRO = ROOT / "tests" / "data" / "micro.yaml"
PROFILE = ROOT / "profiles" / "slurm"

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
