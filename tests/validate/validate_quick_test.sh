#!/usr/bin/env bash
# scripts/validate end to end in its quick form: the stand-in scene (--scene small) for the
# Table I (one seed and two), coercivity and Table I fidelity studies, on a real server with real local workers,
# into a temp dir.
# Checks every file the full validation writes (summary tables, the paper's charts with a point
# per job and the fit, pictures, the speed profiles, the direction check), then that a rerun resumes from the
# database: every job is found by its spec hash and nothing runs again.
#   tests/validate/validate_quick_test.sh BUILD/magbrush
set -euo pipefail
magbrush="$1"
root="$(cd "$(dirname "$0")/../.." && pwd)"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() {
  echo "FAIL: $*"
  echo "--- scripts/validate output:"
  cat "$out/log" "$out/log2" 2>/dev/null || true
  exit 1
}
run() {
  "$root/scripts/validate" --no-build --magbrush "$magbrush" --scene small --workers 2 \
    --out "$out/v" table1 table1-seeds coercivity table1-fidelity
}
run > "$out/log" 2>&1 || fail "scripts/validate exited with $?"

rows() { tail -n +2 "$1" | grep -c .; }
points() { grep -o 'class="pt"' "$1" | wc -l; }
[ "$(rows "$out/v/table1/summary.csv")" -eq 2 ] || fail "table1 summary.csv: not 2 rows"
[ "$(rows "$out/v/coercivity/summary.csv")" -eq 5 ] || fail "coercivity summary.csv: not 5 rows"
grep -q '| job | installed | carriers in nip | shear per contact (uN) |' \
  "$out/v/table1/summary.md" || fail "table1 summary.md has no table of the metrics"
for f in table1/charts/table1-nip.svg table1/charts/table1-shear.svg; do
  [ "$(points "$out/v/$f")" -eq 2 ] || fail "$f: not a point per job"
done
for f in fig-shear-coercivity fig-field-coercivity; do
  [ "$(points "$out/v/coercivity/charts/$f.svg")" -eq 5 ] || fail "$f.svg: not a point per job"
done
grep -q 'class="fit"' "$out/v/coercivity/charts/fig-shear-coercivity.svg" ||
  fail "the coercivity chart has no fitted line"
grep -q 'R^2 = ' "$out/log" || fail "no fit printed"
# Standalone files: well-formed XML with their own styles.
python3 -c 'import sys, xml.dom.minidom
for f in sys.argv[1:]: xml.dom.minidom.parse(f)' "$out"/v/*/charts/*.svg || fail "an SVG is not XML"
grep -q '<style>' "$out/v/table1/charts/table1-nip.svg" || fail "the SVG has no styles"
[ "$(ls "$out"/v/table1/pictures/*_brush.png | wc -l)" -eq 2 ] || fail "not a brush per job"
[ "$(ls "$out"/v/coercivity/pictures/*_potential.png | wc -l)" -eq 5 ] ||
  fail "not an equipotential picture per coercivity job"
head -c 8 "$(ls "$out"/v/table1/pictures/*_brush.png | head -1)" | grep -q PNG || fail "not a PNG"
# The brush speed against the angle: a line per job, labelled by its case, and its CSV.
series() { grep -o 'class="series"' "$1" | wc -l; }
[ "$(series "$out/v/table1/charts/speed-profile.svg")" -eq 2 ] || fail "speed profile: not a line per job"
[ "$(series "$out/v/coercivity/charts/speed-profile.svg")" -eq 5 ] ||
  fail "coercivity speed profile: not a line per job"
head -1 "$out/v/table1/speed-profile.csv" | grep -qx 'angle_deg,without,with' ||
  fail "table1 speed-profile.csv: not one column per case"
head -1 "$out/v/table1-seeds/speed-profile.csv" | grep -q 'without, seed = 1' ||
  fail "table1-seeds speed-profile.csv: cases not labelled by both axes"
for m in carriers_in_nip shear_per_contact_uN; do
  grep -Eq "^\| the study's scene \| $m \| .* \| (pass|FAIL) \|$" "$out/v/table1/direction.md" ||
    fail "direction.md has no verdict for $m"
done
grep -q 'Table I direction check .* (stand-in scene: reported, not enforced)' "$out/log" ||
  fail "the direction check was not reported"
# The second seed: seed 1's pair is table1's (found by spec hash), seed 2's runs; the direction
# per seed, and the seeds compared by their block standard errors.
grep -q '^sweep [0-9]*: 4 jobs (2 cache hits)' "$out/log" || fail "table1-seeds did not reuse table1"
[ "$(rows "$out/v/table1-seeds/summary.csv")" -eq 4 ] || fail "table1-seeds summary.csv: not 4 rows"
for s in 1 2; do
  grep -Eq "^\| seed = $s \| shear_per_contact_uN \| .* \| (pass|FAIL) \|$" \
    "$out/v/table1-seeds/direction.md" || fail "direction.md has no verdict for seed $s"
done
for c in without with; do
  grep -Eq "^\| installed = $c \| carriers in nip \| seed 1: .*; seed 2: .* \| z = [-+][0-9.]+ combined s.e. \| (within noise|seeds differ .*) \|$" \
    "$out/v/table1-seeds/seeds.md" || fail "seeds.md has no comparison of the seeds $c the magnet"
done
# Table I at both fidelities: two method studies collected, their runs compared in one table
# (both cases, reference against automatic), then each fidelity's with against without.
for c in without with; do
  for f in study.csv noise.csv report.md study.svg; do
    [ -s "$out/v/table1-fidelity/$c/$f" ] || fail "table1-fidelity/$c/$f missing"
  done
  grep -q '^reference,reference,' "$out/v/table1-fidelity/$c/study.csv" ||
    fail "table1-fidelity/$c/study.csv has no reference row"
  grep -Eq "^\| $c \| automatic \| shear per contact \(uN\) \| [0-9.e+-]+ \+- [0-9.e+-]+ \| [0-9.e+-]+ \+- [0-9.e+-]+ \| [-+][0-9.]+ % \| [0-9.]+ \| (within noise|differs) \|$" \
    "$out/v/table1-fidelity/summary.md" || fail "table1-fidelity summary.md: no comparison $c"
done
grep -Eq "^\| without \| reference at cutoff 2.5 \| carriers in nip \| .* \| (within noise|differs) \|$" \
  "$out/v/table1-fidelity/summary.md" || fail "table1-fidelity summary.md: no convergence check"
# The automatic choice at a wider cutoff (3 diameters; the 4-diameter one does not fit the
# stand-in scene and is left out there), in both tables.
grep -Eq "^\| with \| the automatic choice at cutoff 3 \| shear per contact \(uN\) \| .* \| (within noise|differs) \|$" \
  "$out/v/table1-fidelity/summary.md" || fail "table1-fidelity summary.md: no cutoff-3 comparison"
grep -Eq "^\| the automatic choice at cutoff 3 \| carriers in nip \| .* \| x[0-9.]+ \| [-0-9.]+ \|$" \
  "$out/v/table1-fidelity/summary.md" || fail "table1-fidelity summary.md: no cutoff-3 direction"
! grep -q "cutoff 4" "$out/v/table1-fidelity/summary.md" ||
  fail "table1-fidelity summary.md: the 4-diameter run on the stand-in scene"
for f in reference automatic; do
  grep -Eq "^\| $f \| carriers in nip \| .* \| x[0-9.]+ \| [-0-9.]+ \|$" \
    "$out/v/table1-fidelity/summary.md" || fail "table1-fidelity summary.md: no $f direction"
done
grep -q "results in $out/v" "$out/log" || fail "no line saying where the results went"

# A rerun: the same sweeps, every job a cache hit, the same tables.
cp "$out/v/coercivity/summary.csv" "$out/first.csv"
run > "$out/log2" 2>&1 || fail "the rerun exited with $?"
grep -q '^sweep [0-9]*: 2 jobs (2 cache hits)' "$out/log2" || fail "the rerun ran table1 again"
grep -q '^sweep [0-9]*: 4 jobs (4 cache hits)' "$out/log2" || fail "the rerun ran table1-seeds again"
grep -q '^sweep [0-9]*: 5 jobs (5 cache hits)' "$out/log2" || fail "the rerun ran coercivity again"
[ "$(grep -Ec 'study sweep [0-9]+: ([0-9]+) jobs \(\1 cache hits\)' "$out/log2")" -eq 2 ] ||
  fail "the rerun ran the fidelity studies again"
cmp -s <(cut -d, -f2- "$out/first.csv") <(cut -d, -f2- "$out/v/coercivity/summary.csv") ||
  fail "the rerun's table differs"
echo "validate quick form: every file written, rerun resumed from the database"
