# Snakemake profile: run the unchanged workflow on a Slurm cluster through
# snakemake-executor-plugin-slurm (pip install -e ".[cluster]").
#
#   timeout -k 30 6h snakemake --profile profiles/slurm --config 'areas=[tiny]'
#
# Every rule declares `threads` (-> --cpus-per-task) and `resources: mem_mb` (-> --mem);
# the per-tile rules' memory comes from measured peaks (workflow/rules/tiles.smk).
# Snakemake traps SIGTERM: wrap it in `timeout -k` so a hung run can be killed.
executor: slurm
# Jobs queued or running at once.
jobs: 50
# Poll job states with squeue, so no accounting database (slurmdbd) is needed. With the
# default (sacct) and accounting_storage/none every poll fails silently and the run hangs.
# squeue needs the cluster's MinJobAge >= 3 x the first status-check delay below.
slurm-status-command: squeue
# First status check after this many seconds (the plugin's default is 40 s).
slurm-init-seconds-before-status-checks: 5
# Rule defaults; a rule's own threads/resources win. Change slurm_partition (and add
# slurm_account) for your cluster.
default-resources:
  slurm_partition: debug
  mem_mb: 1000
  runtime: 60
# A failed job (e.g. one tile) is resubmitted once; finished jobs are never redone.
retries: 1
rerun-incomplete: true
# Output files may appear late on a shared file system [s].
latency-wait: 30
printshellcmds: true
