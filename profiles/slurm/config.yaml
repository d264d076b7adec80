# Run the campaign on a SLURM cluster through Snakemake's own executor:
#   snakemake --profile profiles/slurm [--configfile config/thesis.yaml]
# Needs snakemake-executor-plugin-slurm (pinned in requirements.lock). Set your account and
# partition here or on the command line:
#   --default-resources slurm_account=ACCOUNT slurm_partition=PARTITION
# Each simulation asks for its threads as cpus_per_task, and for a runtime and memory that
# hopper_sim.campaign estimates from the scene size and the measured throughput.
executor: slurm
jobs: 200
latency-wait: 60
# A job killed by a time limit or a node failure is resubmitted and resumes from its
# checkpoint (scene.output.checkpoint_interval), so a retry continues rather than restarts.
retries: 2
default-resources:
  mem_mb: 2000
  runtime: 30
set-resources:
  tables:
    mem_mb: 8000
    runtime: 60
  report:
    runtime: 20
