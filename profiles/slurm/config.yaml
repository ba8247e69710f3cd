# Cluster runs (README, "On a cluster"): .venv/bin/snakemake --workflow-profile profiles/slurm
# Needs snakemake-executor-plugin-slurm (installed with the `workflow` extra). Every option below is
# one of `snakemake --help` (the slurm-* ones are the plugin's). tests/cluster/slurm_local.sh runs
# this profile on a real single-node SLURM.
executor: slurm
jobs: 200                    # cluster jobs queued at once
latency-wait: 60             # s to wait for a job's outputs to appear on a shared file system
rerun-incomplete: true
retries: 1
# Job status from squeue, which every SLURM has. The plugin's default, sacct, needs the
# accounting database (slurmdbd); without one sacct fails, the plugin logs that only at debug
# level and Snakemake waits forever for jobs that have long finished. squeue sees a finished job
# for the controller's MinJobAge (300 s by default), far longer than the polling interval below.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 10   # first poll after 10 s (plugin default 40), then +10 s up to 180 s while nothing finishes
# The heavy rules declare their threads, mem_mb and runtime (workflow/rules/common.smk, sized from
# their benchmark files); the bookkeeping rules are localrules and run in this Snakemake process.
default-resources:
  # Account and partition: the SBATCH_ACCOUNT / SBATCH_PARTITION environment variables sbatch itself
  # reads (empty: the plugin guesses the account from sacct, else submits without one, and takes
  # the cluster's default partition). Or write them here instead: slurm_account: "myaccount".
  slurm_account: "__import__('os').environ.get('SBATCH_ACCOUNT', '')"
  slurm_partition: "__import__('os').environ.get('SBATCH_PARTITION', '')"
  mem_mb: 1000               # only for a rule that declares none
  runtime: 30                # minutes; likewise
# Small per-pair jobs (candidates and metrics take seconds each) in batches: one cluster job runs
# the candidates and metrics of up to 4 hand x object pairs, one after another on one CPU (with
# executor slurm, `cores` caps only what a group job asks for: Snakemake stacks its jobs in
# series instead of asking for a CPU each; the localrules use `local-cores`, all of this machine).
cores: 1
groups:
  sample_candidates: pair
  compute_metrics: pair
group-components:
  pair: 4
