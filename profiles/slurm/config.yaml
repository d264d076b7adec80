# Run the campaign on a SLURM cluster through Snakemake's own executor:
#   export SLURM_ACCOUNT=ACCOUNT SLURM_PARTITION=PARTITION   # either may be left unset
#   snakemake --profile profiles/slurm [--configfile config/thesis.yaml]
# Needs snakemake-executor-plugin-slurm (pinned in requirements.lock). The account and partition
# come from those two environment variables (read below, through Snakemake's YTE templating of
# profiles), so the default resources here are kept: do not pass --default-resources on the
# command line, which replaces this whole block. Unset, the plugin guesses the account (from
# sacct) and takes the cluster's default partition.
# Each simulation asks for its threads as cpus_per_task, and for a runtime and memory that
# hopper_sim.campaign estimates from the scene size and the measured throughput. Only simulations
# are SLURM jobs: every other rule is a localrule (Snakefile) and runs where snakemake runs.
# A cluster without accounting (AccountingStorageType=accounting_storage/none): add
#   --slurm-status-command squeue
# (needs MinJobAge >= 3 x --slurm-init-seconds-before-status-checks, 3 x 40 s by default) and
# leave SLURM_ACCOUNT unset (the plugin checks an account with sacctmgr/sshare, which need it).
__use_yte__: true
__definitions__:
  - import os
executor: slurm
jobs: 200
latency-wait: 60
# A job killed by a time limit or a node failure is resubmitted and resumes from its
# checkpoint (scene.output.checkpoint_interval; at a time limit also the one the run saves on
# SLURM's SIGTERM, well inside its grace time), so a retry continues rather than restarts.
retries: 2
default-resources:
  mem_mb: 2000
  runtime: 30
  ?if os.environ.get("SLURM_ACCOUNT"):
    slurm_account: ?os.environ["SLURM_ACCOUNT"]
  ?if os.environ.get("SLURM_PARTITION"):
    slurm_partition: ?os.environ["SLURM_PARTITION"]
