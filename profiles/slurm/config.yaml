# Run the workflow on a SLURM cluster:  snakemake --profile profiles/slurm
# (needs `pip install -e ".[slurm]"`, the executor plugin; activate the environment first:
# sbatch passes it on to the jobs).  Site settings: partition, account, QoS below.
executor: slurm
jobs: 100                       # jobs in the queue at once
latency-wait: 30                # shared file systems can be slow to show new files
rerun-incomplete: true
printshellcmds: false              # every rule runs a script: the command would print as "None"
default-resources:
  slurm_partition: debug        # your partition
  # slurm_account: myproject    # clusters with accounting: your account, and remove
  #                             # slurm-no-account below
  mem_mb: 1000
  runtime: 30                   # minutes
# the per-tile steps (detect, psf, preselect, cutouts, classify) of a chunk of tiles
# (`tiles_per_job` in config.yaml) form one group; bundle this many chunks into one
# cluster job:
group-components:
  - chunk=1
# clusters without accounting (sacct fails, and the plugin would wait forever):
slurm-no-account: true
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 2
