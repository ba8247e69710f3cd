# Cluster runs: snakemake --workflow-profile profiles/slurm
# Needs snakemake-executor-plugin-slurm (installed with the `workflow` extra).
executor: slurm
jobs: 200
latency-wait: 60
rerun-incomplete: true
retries: 1
default-resources:
  slurm_partition: ""        # set your partition
  runtime: 60                # minutes
  mem_mb: 2000
  cpus_per_task: 1
set-resources:
  simulate_shard:
    runtime: 120
