# Snakemake profile: one machine, the same job graph as profiles/slurm.
#
#   timeout -k 30 6h snakemake --profile profiles/local --config 'areas=[tiny]'
#
# Tiles run as parallel jobs packed by `threads` and `resources: mem_mb`.
cores: 2
# Memory Snakemake may hand out at once [MB]; set to the machine's free memory.
resources:
  mem_mb: 16000
# A failed job (e.g. one tile) is rerun once; finished jobs are never redone.
retries: 1
rerun-incomplete: true
printshellcmds: true
