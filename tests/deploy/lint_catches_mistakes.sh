#!/usr/bin/env bash
# The deploy lint's own test: each case copies deploy/, makes one real mistake in the copy
# (a sed expression), and expects tests/deploy/deploy_lint.mjs to fail on it with the given
# message; the untouched copy must pass. Run by scripts/test after the lint:
#   tests/deploy/lint_catches_mistakes.sh [build/magbrush]
set -euo pipefail
cd "$(dirname "$0")/../.."
binary="${1:-build/magbrush}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# file | sed expression | a piece of the expected FAIL line
cases=(
  "systemd/magbrush-worker@.service|s/^Restart=always/Restrat=always/|Unknown key 'Restrat'"
  "systemd/magbrush-server.service|s/^ProtectSystem=strict/ProtectSystem=strcit/|protect system value"
  "systemd/magbrush-server.service|s/--workers 0/--worker 0/|has no flag --worker"
  "systemd/magbrush-server.service|/^ProtectHome=/d|ProtectHome=yes"
  "systemd/magbrush-worker@.service|/^SystemCallFilter=/d;/^CapabilityBoundingSet=/d;/^RestrictAddressFamilies=/d;/^ProtectKernel/d|exposure"
  "Containerfile|s#^COPY engine/ engine/#COPY engin/ engine/#|COPY source engin/"
  "Containerfile|s/libhdf5-103-1 //|installs libhdf5-103-1"
  "Containerfile|s/libcli11-dev //|installs libcli11-dev"
  "Containerfile|s/^EXPOSE 8080/EXPOSE 8000/|EXPOSE 8000"
  "Containerfile|s/^USER magbrush/USER root/|non-root USER"
  "k8s/server.yaml|s/imagePullPolicy: IfNotPresent/imagePullPolicyy: IfNotPresent/|imagePullPolicyy is not a field"
  "k8s/server.yaml|s/containerPort: 8080/containerPortt: 8080/|required property containerPort"
  "k8s/server.yaml|s/^  replicas: 1/  replicas: \"1\"/|must be integer"
  "k8s/server.yaml|s/type: Recreate/type: RollingUpdate/|strategy Recreate"
  "k8s/server.yaml|s/claimName: magbrush-state/claimName: magbrush-stat/|claims magbrush-stat"
  "k8s/server.yaml|s/path: \/healthz/path: \/health/|on /healthz"
  "k8s/workers.yaml|s/completionMode: Indexed/completionMod: Indexed/|completionMod is not a field"
  "k8s/workers.yaml|s#http://magbrush-server:8080#http://magbrush:8080#|is the Service"
  "k8s/workers.yaml|s/- --idle-exit-s/- --idle-exit/|has no flag --idle-exit"
)

cp -r deploy "$tmp/ok"
if ! MAGBRUSH_DEPLOY_DIR="$tmp/ok" node tests/deploy/deploy_lint.mjs "$binary" > "$tmp/ok.log"; then
  cat "$tmp/ok.log"
  echo "lint_catches_mistakes: the untouched copy of deploy/ failed the lint"
  exit 1
fi
passed=0 failed=0
for c in "${cases[@]}"; do
  IFS='|' read -r file expr expect <<< "$c"
  dir="$tmp/case$((passed + failed))"
  cp -r deploy "$dir"
  sed -i "$expr" "$dir/$file"
  if cmp -s "deploy/$file" "$dir/$file"; then
    echo "FAIL the mistake '$expr' did not change $file (the case is stale)"
    failed=$((failed + 1))
    continue
  fi
  if MAGBRUSH_DEPLOY_DIR="$dir" node tests/deploy/deploy_lint.mjs "$binary" > "$dir.log" 2>&1; then
    echo "FAIL the lint passed $file with '$expr'"
    failed=$((failed + 1))
  elif ! grep -q "^FAIL.*$expect" "$dir.log"; then
    echo "FAIL the lint failed $file with '$expr' but not with \"$expect\":"
    grep '^FAIL' "$dir.log" | head -5
    failed=$((failed + 1))
  else
    echo "  caught: $file '$expr' -> $(grep -m1 "^FAIL.*$expect" "$dir.log")"
    passed=$((passed + 1))
  fi
done
echo "lint mistakes: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
