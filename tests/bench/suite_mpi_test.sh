#!/usr/bin/env bash
# MPI suites ($1 = the mtpbench binary), on a tiny suite of 2 methods (FP and DP quick, 20
# training steps, 2 PushCube demos, 3 seeds x 3 episodes of 12 steps), so 2 trainings can run in
# parallel:
#   - `mpirun -np 2` gives the records of a single-process run (compared without provenance, and
#     without checkpoint hash and fingerprint: each run trains its own checkpoints), and both
#     ranks ran jobs;
#   - rank 1 killed with SIGKILL mid-training (its first checkpoint written: checkpoints every 5
#     steps), then a rerun on 2 ranks resumes that training and ends with the same records;
#   - a job that fails (a corrupt demonstration file in the store; a method override wrong only at
#     train time, while rank 0 is busy training) stops both ranks: non-zero exit, one error line
#     naming the job, no temporary record left, no record written after the failure.
# Skipped (exit 0 with a message) when mpirun is absent or mtpbench was built without MPI.
set -u
bin="$1"
command -v mpirun >/dev/null || { echo "suite MPI: skipped (no mpirun)"; exit 0; }
if [ "$(id -u)" -eq 0 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# Quiet and local: no network interfaces to probe, no per-core binding on a shared machine.
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none
mpi=(mpirun --oversubscribe --allow-run-as-root --bind-to none -np 2)
tmp=$(mktemp -d)
[ -n "${KEEP_TMP:-}" ] && echo "tmp: $tmp"
trap '[ -n "${KEEP_TMP:-}" ] || rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
# shellcheck source=records_lib.sh
source "$(dirname "$0")/records_lib.sh"

{
  echo "name: tiny"
  echo "tasks: [PushCube]"
  echo "methods:"
  echo "  - {policy: fp, preset: quick, label: FP, overrides: {train: {checkpoint_every: 5}}}"
  echo "  - {policy: dp, preset: quick, label: DP, overrides: {train: {checkpoint_every: 5}}}"
  echo "conditions: [clean]"
  echo "seeds: [22, 42, 62]"
  echo "episodes: 3"
  echo "episode_steps: 12"
  echo "demos: 2"
  echo "iterations: 20"
} >"$tmp/two.yaml"

# ---- is this build MPI-enabled? (without MPI every rank would print the plan and run the suite)
"${mpi[@]}" "$bin" suite "$tmp/two.yaml" --out "$tmp/p/tiny" --plan --ranks 2 >"$tmp/p.log" 2>&1 ||
  { cat "$tmp/p.log"; fail "mpirun --plan failed"; }
if [ "$(grep -c "^suite tiny ->" "$tmp/p.log")" -ne 1 ]; then
  echo "suite MPI: skipped (mtpbench built without MPI)"
  exit 0
fi
grep -q "schedule  9 jobs on 2 ranks" "$tmp/p.log" || { cat "$tmp/p.log"; fail "no schedule line in the plan"; }

# ---- reference: one process ----
"$bin" suite "$tmp/two.yaml" --out "$tmp/a/tiny" --no-progress >"$tmp/a.log" 2>&1 ||
  { cat "$tmp/a.log"; fail "single-process suite failed"; }
[ "$(ls "$tmp/a/tiny/records" | wc -l)" -eq 6 ] || fail "single-process run: expected 6 records"

# ---- two ranks ----
"${mpi[@]}" "$bin" suite "$tmp/two.yaml" --out "$tmp/m/tiny" >"$tmp/m.log" 2>&1 ||
  { cat "$tmp/m.log"; fail "mpirun -np 2 suite failed"; }
[ "$(ls "$tmp/m/tiny/records")" = "$(ls "$tmp/a/tiny/records")" ] || fail "MPI run wrote other record files"
diff <(strip_records "$tmp/a/tiny/records") <(strip_records "$tmp/m/tiny/records") >/dev/null ||
  fail "records of mpirun -np 2 differ from a single-process run"
grep -q "\[rank 0\] train PushCube" "$tmp/m.log" && grep -q "\[rank 1\] train PushCube" "$tmp/m.log" ||
  { cat "$tmp/m.log"; fail "the two trainings did not run on both ranks"; }
[ "$(grep -c "suite tiny done" "$tmp/m.log")" -eq 1 ] || fail "want one summary line (rank 0)"
[ -s "$tmp/m/tiny/tables.md" ] || fail "MPI run wrote no tables"
ls "$tmp/m/tiny/records" | grep -q tmp && fail "a temporary record file was left"

# ---- rank 1 killed mid-training (after its first checkpoint), rerun on 2 ranks ----
"${mpi[@]}" "$bin" suite "$tmp/two.yaml" --out "$tmp/k/tiny" >"$tmp/k.log" 2>&1 &
mpid=$!
for _ in $(seq 1 2400); do
  ls "$tmp/k/store/checkpoints/PushCube/"dp_*.ckpt >/dev/null 2>&1 && break
  kill -0 $mpid 2>/dev/null || break
  sleep 0.02
done
killed=0
for p in $(pgrep -P $mpid); do  # the ranks are mpirun's children
  if tr '\0' '\n' <"/proc/$p/environ" 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=1"; then
    kill -9 "$p" && killed=1
  fi
done
wait $mpid 2>/dev/null
[ "$killed" -eq 1 ] || echo "note: rank 1 had finished before the kill"
before=$(ls "$tmp/k/tiny/records/" 2>/dev/null | grep -c '\.json$')
[ "$before" -lt 6 ] || echo "note: the run finished before the kill ($before records)"
"${mpi[@]}" "$bin" suite "$tmp/two.yaml" --out "$tmp/k/tiny" >"$tmp/k2.log" 2>&1 ||
  { cat "$tmp/k2.log"; fail "rerun after the kill failed"; }
grep -q "resuming at step" "$tmp/k2.log" || echo "note: no training was resumed (killed after the trainings)"
[ "$(ls "$tmp/k/tiny/records")" = "$(ls "$tmp/a/tiny/records")" ] || fail "record files differ after kill + rerun"
diff <(strip_records "$tmp/a/tiny/records") <(strip_records "$tmp/k/tiny/records") >/dev/null ||
  fail "records differ after a rank was killed and the suite rerun"
ls "$tmp/k/tiny/records" | grep -q tmp && fail "a temporary record file was left"

# ---- a failing job stops every rank: one error line naming the job, no temporary record ----
# (the demos folder named as the first run named it: the name carries the world)
demos=$(basename "$(ls -d "$tmp"/a/store/demos/PushCube_n2*)")
mkdir -p "$tmp/x/store/demos/$demos"
head -c 4096 /dev/urandom >"$tmp/x/store/demos/$demos/trajectory.h5"
timeout 300 "${mpi[@]}" "$bin" suite "$tmp/two.yaml" --out "$tmp/x/tiny" >"$tmp/x.log" 2>&1
rc=$?
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] || { cat "$tmp/x.log"; fail "failing suite: exit $rc (want non-zero, no timeout)"; }
errs=$(grep "error: " "$tmp/x.log")
[ "$(grep -c . <<<"$errs")" -eq 1 ] || { cat "$tmp/x.log"; fail "want exactly one error line"; }
grep -qE "error: job 'train PushCube (fp|dp)' failed on rank [01]: .*trajectory.h5" <<<"$errs" ||
  fail "the error line does not name the job and the file: $errs"
ls "$tmp/x/tiny/records" 2>/dev/null | grep -q tmp && fail "a temporary record file was left"

# ---- a job failing while the other rank is busy: a method whose override (state_dim) is wrong
# only for the dataset, so it fails at train time, next to a 200-step training on rank 0 ----
{
  echo "name: bad"
  echo "tasks: [PushCube]"
  echo "methods:"
  echo "  - {policy: fp, preset: quick}"
  echo "  - {policy: dp, preset: quick, name: bad, overrides: {state_dim: 3}}"
  echo "conditions: [clean]"
  echo "seeds: [22]"
  echo "episodes: 3"
  echo "episode_steps: 12"
  echo "demos: 2"
  echo "iterations: 200"
} >"$tmp/bad.yaml"
timeout 300 "${mpi[@]}" "$bin" suite "$tmp/bad.yaml" --out "$tmp/y/bad" >"$tmp/y.log" 2>&1
rc=$?
[ "$rc" -eq 2 ] || { cat "$tmp/y.log"; fail "train-time failure: exit $rc (want 2)"; }
errs=$(grep "error: " "$tmp/y.log")
[ "$(grep -c . <<<"$errs")" -eq 1 ] || { cat "$tmp/y.log"; fail "want exactly one error line"; }
grep -qE "error: job 'train PushCube bad' failed on rank 1: .*state_dim 3" <<<"$errs" ||
  fail "the error line does not name the job and the problem: $errs"
grep -q "train PushCube fp: loss" "$tmp/y.log" && echo "note: rank 0 finished its training before the stop"
ls "$tmp/y/bad/records" 2>/dev/null | grep -q . && fail "records were written after the failure"
echo "suite MPI: ok"
