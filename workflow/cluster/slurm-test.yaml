# Overlay for the SLURM check (workflow/cluster/slurm-local.sh): the README's cluster options for
# timing jobs, an exclusive node each, with a run-time limit in minutes.
timing_resources:
  slurm_extra: "'--exclusive'"
  runtime: 30
