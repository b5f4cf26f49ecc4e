#!/bin/bash
# magbrush workers as a Slurm array job (template of `magbrush slurm submit`, which fills in
# every {{NAME}} and submits it; `--dry-run` writes the filled script and prints the sbatch line).
#
# One array task = one `magbrush worker` on one core (cpus-per-task = the jobs' /run/threads),
# running job after job from the server's queue until it has done --max-jobs of them (0: no
# limit), the queue has stayed empty for --idle-exit-s, or Slurm stops it. The server keeps the
# queue; Slurm only provides the cores. Per core, not per job: a task given back by scancel,
# preemption or its time limit leaves its job queued, and it is the other tasks, still running,
# that take it up (one task per job, each with --max-jobs 1, would leave that job with no worker).
#
# The cluster must provide a file system shared by the nodes for {{WORK_DIR}}: the workers
# write job N as magbrush-job-N.h5 there, with its checkpoints, and the task that takes up a
# released or dead worker's job resumes it from that file. The nodes must reach the server's URL.
# The bearer token, when the server has one, comes from $MAGBRUSH_TOKEN in the environment of
# sbatch (exported to the tasks by default); it is never written into this file.
#
# Stopping: Slurm sends SIGTERM on scancel, preemption and at the time limit (--signal below:
# {{SIGNAL_S}} s before it), then SIGKILL after the cluster's KillWait. The worker stops at a step
# boundary (at the next scheduled checkpoint when that is within --stop-grace-s), keeps its
# partial file, gives its lease back (the job is queued again at once) and exits 0.
#SBATCH --job-name={{JOB_NAME}}
#SBATCH --array=0-{{ARRAY_LAST}}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task={{CPUS_PER_TASK}}
{{TIME_DIRECTIVE}}
{{PARTITION_DIRECTIVE}}
#SBATCH --signal=B:TERM@{{SIGNAL_S}}
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output={{LOG_DIR}}/%A_%a.log
set -euo pipefail

# exec: the worker is the batch step's process itself, so Slurm's SIGTERM reaches it directly.
exec {{MAGBRUSH}} worker \
  --server {{SERVER}} \
  --max-jobs {{MAX_JOBS}} \
  --work-dir {{WORK_DIR}} \
  --idle-exit-s {{IDLE_EXIT_S}} \
  --stop-grace-s {{STOP_GRACE_S}} \
  --name "slurm-${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}-$(hostname -s)"
