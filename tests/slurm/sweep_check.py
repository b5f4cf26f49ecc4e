#!/usr/bin/env python3
"""The API side of tests/slurm/slurm_test.sh: polls and checks over HTTP in one process each.

  sweep_check.py cancel API LOW HIGH TIMEOUT_S    -> waits for a running job at progress LOW-HIGH,
                                                    scancels the array task that holds it, waits
                                                    until the job leaves that task: prints "JOB
                                                    TASK PROGRESS SECONDS STATE"
  sweep_check.py finished API SWEEP TIMEOUT_S     -> waits until the sweep is finished
  sweep_check.py once API SWEEP JOBS VICTIM       -> "RESUMED_FROM STEPS WALL_S OTHERS_WALL_S" of
                                                    VICTIM (and the others' mean) after checking
                                                    that all JOBS succeeded exactly once and only
                                                    VICTIM resumed
Exits 1 with the reason on stderr when a wait times out or a check fails.
"""
import json
import re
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
    if cmd == "cancel":
        low, high, timeout_s = float(argv[3]), float(argv[4]), float(argv[5])

        def running():
            for j in get(api, "/jobs?limit=1000")["jobs"]:
                p = j.get("progress") or 0.0
                if j["state"] == "running" and low <= p <= high:
                    return j
            return None

        victim = poll(timeout_s, "a running job at progress %s-%s" % (low, high), running)
        owner = victim["lease_owner"]
        m = re.match(r"slurm-([0-9]+_[0-9]+)-", owner)
        if not m:
            fail("job %d is held by %r, not by an array task" % (victim["id"], owner))
        started = time.monotonic()
        subprocess.run(["scancel", m.group(1)], check=True)

        def released():  # queued again, or already claimed by another task
            j = get(api, "/jobs/%d" % victim["id"])
            if j["state"] == "running" and j["lease_owner"] == owner:
                return None
            return j["state"] + ("" if j["state"] != "running" else "_by_" + j["lease_owner"])

        state = poll(10, "job %d to leave %s" % (victim["id"], owner), released)
        print(victim["id"], m.group(1), "%.3f" % victim["progress"],
              "%.2f" % (time.monotonic() - started), state)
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
        others = [j["summary"]["wall_time_s"] for j in jobs if j["id"] != victim]
        print(v["resumed_from_step"], v["steps"], "%.1f" % v["wall_time_s"],
              "%.1f" % (sum(others) / len(others)))
    else:
        fail("unknown command " + cmd)


if __name__ == "__main__":
    main(sys.argv)
