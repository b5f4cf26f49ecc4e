#!/usr/bin/env python3
"""The API side of tests/slurm/slurm_test.sh: polls and checks over HTTP in one process each.

  sweep_check.py running API LOW HIGH TIMEOUT_S   -> "JOB OWNER PROGRESS" of a running job
                                                    whose progress is in [LOW, HIGH]
  sweep_check.py requeued API JOB OWNER TIMEOUT_S COMMAND...
                                                -> runs COMMAND (the scancel), then "SECONDS
                                                   STATE" once OWNER no longer runs the job
  sweep_check.py finished API SWEEP TIMEOUT_S     -> waits until the sweep is finished
  sweep_check.py once API SWEEP JOBS VICTIM       -> "RESUMED_FROM STEPS" of VICTIM after checking
                                                    that all JOBS succeeded exactly once and only
                                                    VICTIM resumed
Exits 1 with the reason on stderr when a wait times out or a check fails.
"""
import json
import subprocess
import sys
import time
import urllib.request


def get(api, path):
    with urllib.request.urlopen(api + path, timeout=10) as r:
        return json.load(r)


def fail(why):
    print("sweep_check: " + why, file=sys.stderr)
    sys.exit(1)


def poll(timeout_s, what, condition):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        result = condition()
        if result is not None:
            return result
        time.sleep(0.05)
    fail("timed out after %s s waiting for %s" % (timeout_s, what))


def main(argv):
    cmd, api = argv[1], argv[2]
    if cmd == "running":
        low, high, timeout_s = float(argv[3]), float(argv[4]), float(argv[5])

        def running():
            for j in get(api, "/jobs?limit=1000")["jobs"]:
                p = j.get("progress") or 0.0
                if j["state"] == "running" and low <= p <= high:
                    return "%d %s %.3f" % (j["id"], j["lease_owner"], p)
            return None

        print(poll(timeout_s, "a running job at progress %s-%s" % (low, high), running))
    elif cmd == "requeued":
        job, owner, timeout_s, command = argv[3], argv[4], float(argv[5]), argv[6:]
        started = time.monotonic()
        subprocess.run(command, check=True)

        def requeued():  # queued again, or already claimed by another task
            j = get(api, "/jobs/" + job)
            if j["state"] == "running" and j["lease_owner"] == owner:
                return None
            return j["state"] + ("" if j["state"] != "running" else " by " + j["lease_owner"])

        state = poll(timeout_s, "job %s to leave %s" % (job, owner), requeued)
        print("%.2f %s" % (time.monotonic() - started, state))
    elif cmd == "finished":
        sweep, timeout_s = argv[3], float(argv[4])
        poll(timeout_s, "sweep %s to finish" % sweep,
             lambda: True if get(api, "/sweeps/" + sweep)["finished"] else None)
    elif cmd == "once":
        sweep, count, victim = argv[3], int(argv[4]), int(argv[5])
        jobs = get(api, "/jobs?sweep=%s&limit=1000" % sweep)["jobs"]
        if len(jobs) != count:
            fail("%d jobs in sweep %s, expected %d" % (len(jobs), sweep, count))
        for j in jobs:
            if j["state"] != "succeeded":
                fail("job %d is %s: %s" % (j["id"], j["state"], json.dumps(j.get("error"))))
            # A released claim is given back, so a job that ran once to completion has 1.
            if j["attempts"] != 1:
                fail("job %d has %d attempts: it ran more than once" % (j["id"], j["attempts"]))
            resumed = j["summary"]["resumed_from_step"]
            if (j["id"] == victim) != (resumed > 0):
                fail("job %d: resumed_from_step %d" % (j["id"], resumed))
        rows = get(api, "/summary?sweep=" + sweep)["rows"]
        if len(rows) != count:
            fail("%d summary rows for %d jobs" % (len(rows), count))
        v = get(api, "/jobs/%d" % victim)["summary"]
        print(v["resumed_from_step"], v["steps"])
    else:
        fail("unknown command " + cmd)


if __name__ == "__main__":
    main(sys.argv)
