#!/usr/bin/env bash
# The Slurm scale-out test (issue 14): real munged, slurmctld and slurmd on this machine, with a
# one-node configuration generated in a temp dir (own ports, pid files, state and spool
# directories, munge key and socket: nothing of the machine's own Slurm or munge is touched), a
# real `magbrush serve` on loopback with no local workers, a sweep of 4 short jobs, and
# `magbrush slurm submit`, so that the only workers are Slurm array tasks. One task is
# scancelled while its job runs: the job must be queued again at once (the worker releases its
# lease), resumed by another task from its checkpoint (resumed_from_step > 0, and the worker's
# log line), and every job must succeed exactly once. Everything is stopped and removed on exit,
# on failure too. Exits 77 (ctest: skipped) with the reason where the machine cannot run the
# daemons: not root, Slurm or munge not installed, or a daemon that does not come up.
#
# usage: tests/slurm/slurm_test.sh [path/to/magbrush]   (default build/magbrush)
set -euo pipefail
src="$(cd "$(dirname "$0")/../.." && pwd)"
magbrush="$(readlink -f "${1:-$src/build/magbrush}")"
t_start=$(date +%s.%N)
elapsed() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$1" "$(date +%s.%N)"; }
say() { echo "slurm_test [$(elapsed "$t_start") s]: $*"; }
skip() {
  echo "slurm_test: SKIPPED: $*"
  exit 77
}

[ -x "$magbrush" ] || { echo "slurm_test: no magbrush executable at $magbrush" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || skip "not root: slurmd must run as root (it starts each task as its user), and this test runs its own daemons"
for cmd in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo python3 curl; do
  command -v "$cmd" > /dev/null || skip "'$cmd' is not installed (scripts/setup installs slurm-wlm, munge)"
done

tmp="$(mktemp -d /tmp/magbrush-slurm-XXXXXX)"
chmod 0755 "$tmp"
daemon_pids=()
server_pid=""
cleanup() {
  local rc=$?
  set +e
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ]; then
    scancel --quiet --full --signal=KILL --name=magbrush-sweep-1 > /dev/null 2>&1
    for _ in $(seq 50); do
      [ -z "$(squeue -h 2> /dev/null)" ] && break
      sleep 0.2
    done
  fi
  [ -n "$server_pid" ] && kill "$server_pid" 2> /dev/null
  for ((i = ${#daemon_pids[@]} - 1; i >= 0; i--)); do kill "${daemon_pids[i]}" 2> /dev/null; done
  for p in "${daemon_pids[@]}" $server_pid; do
    for _ in $(seq 50); do
      kill -0 "$p" 2> /dev/null || break
      sleep 0.1
    done
    kill -9 "$p" 2> /dev/null
  done
  # Any process left that names this test's directory (a task's worker, its slurmstepd): ours.
  for f in $(grep -lsF "$tmp" /proc/[0-9]*/cmdline); do
    p="${f#/proc/}"
    p="${p%/cmdline}"
    [ "$p" != $$ ] && kill -9 "$p" 2> /dev/null
  done
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 77 ]; then
    echo "slurm_test: FAILED (status $rc); logs:" >&2
    for f in "$tmp"/slurm/log/*.log "$tmp"/serve.log "$tmp"/job/logs/*.log; do
      [ -f "$f" ] && { echo "---- $f" >&2; tail -n 25 "$f" >&2; }
    done
  fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# ---- munge: own key, socket, pid, log and seed files; its directories 0755 (munged checks)
mkdir -p "$tmp"/munge/{etc,lib,log,run} "$tmp"/slurm/{state,spool,log}
chmod 0755 "$tmp"/munge "$tmp"/munge/*
mungekey -c -k "$tmp/munge/etc/munge.key" > /dev/null
socket="$tmp/munge/run/munge.socket"
munged -F --socket="$socket" --key-file="$tmp/munge/etc/munge.key" \
  --pid-file="$tmp/munge/run/munged.pid" --log-file="$tmp/munge/log/munged.log" \
  --seed-file="$tmp/munge/lib/munged.seed" > "$tmp/munge/log/stdout" 2>&1 &
daemon_pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || skip "munged did not start: $(tail -n 3 "$tmp/munge/log/munged.log" 2> /dev/null)"

# ---- Slurm: a one-node cluster of this host, on two free ports
host="$(hostname -s)"
getent hosts "$host" > /dev/null || skip "the host name '$host' does not resolve (Slurm needs it)"
read -r ctld_port d_port < <(python3 -c "
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(('127.0.0.1', 0))
print(*[x.getsockname()[1] for x in s])")
export SLURM_CONF="$tmp/slurm.conf"
cat > "$SLURM_CONF" << EOF
ClusterName=magbrushtest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$tmp/slurm/state
SlurmdSpoolDir=$tmp/slurm/spool
SlurmctldPidFile=$tmp/slurm/slurmctld.pid
SlurmdPidFile=$tmp/slurm/slurmd.pid
SlurmctldLogFile=$tmp/slurm/log/slurmctld.log
SlurmdLogFile=$tmp/slurm/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
KillWait=30
NodeName=$host CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=magbrush Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" > "$tmp/slurm/log/slurmctld.stdout" 2>&1 &
daemon_pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$tmp/slurm/log/slurmd.stdout" 2>&1 &
daemon_pids+=($!)
for _ in $(seq 100); do
  [ "$(sinfo -h -o %t 2> /dev/null)" = "idle" ] && break
  sleep 0.2
done
[ "$(sinfo -h -o %t 2> /dev/null)" = "idle" ] ||
  skip "the one-node Slurm cluster did not come up: $(tail -n 3 "$tmp"/slurm/log/*.log | tr '\n' ' ')"
say "munged, slurmctld and slurmd up ($(sinfo -h -o '%P %D node(s) %c CPUs %t'))"

# ---- the magbrush server on loopback, with no workers of its own
"$magbrush" serve --port 0 --workers 0 --db "$tmp/magbrush.db" --data "$tmp/data" \
  --schemas "$src/schemas" --heartbeat-s 0.3 --lease-s 120 > "$tmp/serve.out" 2> "$tmp/serve.log" &
server_pid=$!
url=""
for _ in $(seq 100); do
  url="$(sed -n 's/.*listening on \([^ ]*\).*/\1/p' "$tmp/serve.out")"
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || { echo "slurm_test: magbrush serve did not start" >&2; exit 1; }
api="$url/api/v1"
check() { python3 "$src/tests/slurm/sweep_check.py" "$1" "$api" "${@:2}"; }

# 4 jobs of the small scene with 400 carriers, 1.9e-3 s each (38,000 steps: 5 s on an idle core,
# several times that on a loaded machine) with a checkpoint every 1e-4 s
python3 - "$src/schemas/examples/small.json" > "$tmp/sweep.json" << 'EOF'
import json, sys
base = json.load(open(sys.argv[1]))
base["carriers"]["count"] = 400
base["run"].update(warmup_s=1e-4, duration_s=1.9e-3, progress_interval_s=0.1)
base["outputs"].update(snapshot_interval_s=5e-4, checkpoint_interval_s=1e-4)
print(json.dumps({"name": "slurm test", "mode": "grid", "base": base,
                  "axes": [{"pointer": "/magnets/counter_magnet/angle_deg",
                            "values": [-6.0, -3.0, 0.0, 3.0]}]}))
EOF
sweep="$("$magbrush" submit "$tmp/sweep.json" --server "$url" | sed -n 's/^sweep \([0-9]*\):.*/\1/p')"
[ "$sweep" = 1 ] || { echo "slurm_test: the sweep was not accepted (id '$sweep')" >&2; exit 1; }

# ---- the array: --dry-run writes the script and submits nothing; then the real submission
dry="$("$magbrush" slurm submit "$sweep" --server "$url" --dir "$tmp/job" --dry-run 2> /dev/null)"
grep -q "^script: $tmp/job/magbrush-workers.sbatch$" <<< "$dry"
grep -q "sbatch' '--parsable' '$tmp/job/magbrush-workers.sbatch'$" <<< "$dry"
grep -q "^#SBATCH --array=0-3$" "$tmp/job/magbrush-workers.sbatch"
[ -z "$(squeue -h)" ] || { echo "slurm_test: --dry-run submitted something" >&2; exit 1; }
# --stop-grace-s 0: the scancelled worker stops at once and keeps its last checkpoint
# (the run-on to the next checkpoint is covered by tests/server/cli/worker_signal_test.cc).
out="$("$magbrush" slurm submit "$sweep" --server "$url" --dir "$tmp/job" --time 10 \
  --idle-exit-s 4 --stop-grace-s 0 --signal-s 60 2> /dev/null)"
array_id="$(sed -n 's/^submitted Slurm array job \([0-9]*\) (4 tasks).*/\1/p' <<< "$out")"
[ -n "$array_id" ] || { echo "slurm_test: unexpected output of slurm submit: $out" >&2; exit 1; }
say "array job $array_id submitted: $(squeue -h -r | wc -l) tasks"

# ---- scancel the task whose job is 30-60 % done (past its first checkpoints), in one process
# with the poll, so the job cannot finish in between
read -r victim_job task progress_at_cancel t_requeued requeued < <(check cancel 0.3 0.6 600)
say "scancel $task (job $victim_job at progress $progress_at_cancel): the job $requeued" \
  "$t_requeued s later (the lease is 120 s: a release, not an expiry)"
t_cancel=$(date +%s.%N)

# ---- every job succeeds, exactly once; the cancelled one resumed from its checkpoint
check finished "$sweep" 300
t_done=$(elapsed "$t_cancel")
read -r resumed_from steps resumed_wall_s full_wall_s < <(check once "$sweep" 4 "$victim_job")
grep -qE "job $victim_job: .*stopped for a shutdown; partial file kept" "$tmp/job/logs/$task.log" ||
  { echo "slurm_test: the cancelled task's log lacks its stop line" >&2; exit 1; }
say "sweep done $t_done s after the release; job $victim_job resumed from step $resumed_from of" \
  "$steps (its resumed run ${resumed_wall_s} s of wall time, an undisturbed job ${full_wall_s} s)"
# The tasks end by themselves once the queue stays empty (--idle-exit-s 4).
for _ in $(seq 150); do
  [ -z "$(squeue -h)" ] && break
  sleep 0.2
done
[ -z "$(squeue -h)" ] || { echo "slurm_test: array tasks still running: $(squeue -h)" >&2; exit 1; }
[ -z "$(ls -A "$tmp/job/work")" ] || { echo "slurm_test: files left in the work directory: $(ls "$tmp/job/work")" >&2; exit 1; }
say "PASSED: 4 jobs on 4 array tasks, one scancelled mid-job and resumed elsewhere; all tasks ended"
