# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in environment.txt).
#   snakemake --profile profiles/slurm
# Set your account/partition below (or with --default-resources on the command line).
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: false
default-resources:
  slurm_partition: "standard"
  slurm_account: "your_account"
  mem_mb: 2000
  runtime: 10          # minutes
  cpus_per_task: 1
# design-space sweeps (docs/sweeps.md): 8 blocks of points per cluster job (the rules' group
# `sweep_blocks`); each block is one process over its points
group-components:
  - "sweep_blocks=8"
