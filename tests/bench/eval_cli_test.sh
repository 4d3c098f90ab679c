#!/usr/bin/env bash
# CLI checks of the evaluation commands ($1 = the mtpbench binary), on a tiny suite (2 PushCube
# demos, FP quick trained for 20 steps, 3 episodes x 12 steps per cell):
#   - bad input (unknown task / policy / condition / key, malformed YAML, a missing checkpoint, a
#     record from another checkpoint) exits 2 with one line naming the key or file, writes nothing;
#   - a suite killed with SIGKILL after its first record and restarted ends with exactly the
#     records of an uninterrupted run (compared without wall-time, date and host fields);
#   - on a fresh clone (records, no store) `suite` keeps the records, `run` redoes them;
#   - a suite reusing another's records (`reuse:`) copies in those of the same cells only;
#   - `tables` is byte-identical when the records are unchanged; `eval` reproduces a cell.
set -u
bin="$1"
tmp=$(mktemp -d)
[ -n "${KEEP_TMP:-}" ] && echo "tmp: $tmp"
trap '[ -n "${KEEP_TMP:-}" ] || rm -rf "$tmp"' EXIT
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$(dirname "$0")/cli_lib.sh"
# shellcheck source=records_lib.sh
source "$(dirname "$0")/records_lib.sh"


suite() {  # FILE [extra lines...]
  local f="$1"
  shift
  {
    echo "name: tiny"
    echo "tasks: [PushCube]"
    echo "methods:"
    echo "  - {policy: fp, preset: quick, label: FP}"
    echo "conditions: [clean, green_light]"
    echo "seeds: [22, 42, 62]"
    echo "episodes: 3"
    echo "episode_steps: 12"
    echo "demos: 2"
    echo "iterations: 20"
    for l in "$@"; do echo "$l"; done
  } >"$f"
}

# ---- bad suites: rejected before any work, naming the key/value and the file ----
suite "$tmp/ok.yaml"
sed 's/tasks: \[PushCube\]/tasks: [PushCube, FlyCube]/' "$tmp/ok.yaml" >"$tmp/badtask.yaml"
expect_error 2 "badtask.yaml': tasks[1]: unknown task 'FlyCube'" suite "$tmp/badtask.yaml" --out "$tmp/bad"
sed 's/policy: fp/policy: zz/' "$tmp/ok.yaml" >"$tmp/badpolicy.yaml"
expect_error 2 "methods[0].policy: unknown policy 'zz'" suite "$tmp/badpolicy.yaml" --out "$tmp/bad"
sed 's/green_light/purple_light/' "$tmp/ok.yaml" >"$tmp/badcond.yaml"
expect_error 2 "conditions[1]: unknown condition 'purple_light'" suite "$tmp/badcond.yaml" --out "$tmp/bad"
suite "$tmp/badkey.yaml" "episdes: 4"
expect_error 2 "episdes" suite "$tmp/badkey.yaml" --out "$tmp/bad"
suite "$tmp/badoverride.yaml"
sed -i 's/label: FP}/label: FP, overrides: {train: {lrate: 1}}}/' "$tmp/badoverride.yaml"
expect_error 2 "train.lrate" suite "$tmp/badoverride.yaml" --out "$tmp/bad"
suite "$tmp/baddiff.yaml" "differences: [[fp, dp]]"
expect_error 2 "differences[0]: unknown method 'dp'" suite "$tmp/baddiff.yaml" --out "$tmp/bad"
suite "$tmp/baddiff2.yaml" "differences: [[fp]]"
expect_error 2 "differences[0]: expected [a, b], two different method names" suite "$tmp/baddiff2.yaml" --out "$tmp/bad"
printf 'name: x\ntasks: [PushCube\n' >"$tmp/malformed.yaml"
expect_error 2 "malformed.yaml" suite "$tmp/malformed.yaml" --out "$tmp/bad"
[ ! -e "$tmp/bad" ] && [ ! -e "$tmp/store" ] || fail "a rejected suite wrote something"
expect_error 2 "--checkpoint '$tmp/none.ckpt' does not exist" eval --checkpoint "$tmp/none.ckpt" --task PushCube
expect_error 2 "no plan.json and no records" tables --results "$tmp/empty"

# ---- the reference run, uninterrupted ----
"$bin" suite "$tmp/ok.yaml" --out "$tmp/a/tiny" --no-progress >"$tmp/a.log" 2>&1 || { cat "$tmp/a.log"; fail "suite run failed"; }
n=$(ls "$tmp/a/tiny/records" | wc -l)
[ "$n" -eq 6 ] || fail "expected 6 records, got $n"
[ -s "$tmp/a/tiny/tables.md" ] || fail "no tables.md"
# --no-progress: no bar (demos, training, evaluation), the log lines instead
! grep -qE "\[[#.]{10,}\]" "$tmp/a.log" || { cat "$tmp/a.log"; fail "--no-progress printed a progress bar"; }
grep -q "\] demos PushCube -> " "$tmp/a.log" || { cat "$tmp/a.log"; fail "no log line for the demos"; }
[ "$(grep -c "\] cell PushCube fp " "$tmp/a.log")" -eq 6 ] || { cat "$tmp/a.log"; fail "want one log line per cell"; }
"$bin" suite "$tmp/ok.yaml" --out "$tmp/a/tiny" --plan >"$tmp/plan.log" 2>&1 || fail "plan failed"
grep -q "evaluate  0 of 6 cells" "$tmp/plan.log" || { cat "$tmp/plan.log"; fail "plan of a finished suite is not empty"; }

# ---- what a record says of its checkpoint: the trained step, a path relative to the store ----
python3 - "$tmp/a/tiny/records" <<'PY' || fail "records do not carry the checkpoint's step and store-relative path"
import json, os, sys
for f in os.listdir(sys.argv[1]):
    c = json.load(open(os.path.join(sys.argv[1], f)))["checkpoint"]
    assert c["step"] == 20 and c["path"].startswith("checkpoints/PushCube/"), c
PY

# ---- a second run on a locked results folder stops at once, naming the holder ----
echo 4242 >"$tmp/a/tiny/.lock"
bash -c 'exec 9>>"$1" && flock 9 && exec sleep 30' _ "$tmp/a/tiny/.lock" &  # one process holds it
holder=$!
for _ in $(seq 1 100); do flock -n "$tmp/a/tiny/.lock" true 2>/dev/null || break; sleep 0.05; done
expect_error 2 "is in use by process 4242" suite "$tmp/ok.yaml" --out "$tmp/a/tiny"
kill $holder 2>/dev/null
wait $holder 2>/dev/null
# A lock file left by a dead process is taken over (the kernel dropped its lock).
"$bin" suite "$tmp/ok.yaml" --out "$tmp/a/tiny" --no-progress >"$tmp/stale.log" 2>&1 || { cat "$tmp/stale.log"; fail "a stale lock file blocked the suite"; }

# ---- a stored checkpoint that is not what its name says: refused before any work ----
mkdir -p "$tmp/m/store/checkpoints/PushCube"
suite "$tmp/more.yaml"
sed -i 's/^iterations: 20$/iterations: 21/' "$tmp/more.yaml"
name=$(basename "$("$bin" suite "$tmp/more.yaml" --out "$tmp/m/tiny" --plan 2>&1 | grep -oE 'fp_quick_[0-9a-f]+_d2_s42.ckpt' | head -1)")
[ -n "$name" ] || fail "no checkpoint name in the plan"
cp "$(ls "$tmp/a/store/checkpoints/PushCube/"*.ckpt)" "$tmp/m/store/checkpoints/PushCube/$name"
cp -r "$tmp/a/store/demos" "$tmp/m/store/"
expect_error 2 "was made with train.iterations = 20 but the config has train.iterations = 21" \
  suite "$tmp/more.yaml" --out "$tmp/m/tiny" --plan

# ---- a checkpoint whose bytes changed (one flipped byte in a weight) is refused ----
good=$(ls "$tmp/a/store/checkpoints/PushCube/"*.ckpt)
cp "$good" "$tmp/flipped.ckpt"
python3 - "$tmp/flipped.ckpt" <<'PY'
import sys, zipfile
path = sys.argv[1]
z = zipfile.ZipFile(path)
e = max(z.infolist(), key=lambda i: i.compress_size)
with open(path, "r+b") as f:
    f.seek(e.header_offset + 26)
    n, m = (int.from_bytes(f.read(2), "little") for _ in range(2))
    at = e.header_offset + 30 + n + m + e.compress_size // 2
    f.seek(at); b = f.read(1); f.seek(at); f.write(bytes([b[0] ^ 0xFF]))
PY
expect_error 2 "fails its CRC-32 check" eval --checkpoint "$tmp/flipped.ckpt" --task PushCube --episodes 1 --out "$tmp/flip.json"
[ ! -e "$tmp/flip.json" ] || fail "a corrupt checkpoint was evaluated"

# ---- `run` on a fresh clone: the committed records without their checkpoint store ----
mkdir -p "$tmp/f/tiny"
cp -r "$tmp/a/tiny/records" "$tmp/f/tiny/"
"$bin" run --suite "$tmp/ok.yaml" --out "$tmp/f/tiny" --no-progress >"$tmp/f.log" 2>&1 || { cat "$tmp/f.log"; fail "run with records but no store failed"; }
[ "$(ls "$tmp/f/tiny/records" | wc -l)" -eq 6 ] || fail "run on a fresh clone did not regenerate the 6 records"
[ -s "$tmp/f/tiny/tables.md" ] || fail "run on a fresh clone wrote no tables"

# ---- `suite` on a fresh clone: the records stand, nothing is trained; one record missing: the
# pair is trained and all its cells redone (to the same records: training is deterministic) ----
mkdir -p "$tmp/h/tiny"
cp -r "$tmp/a/tiny/records" "$tmp/h/tiny/"
"$bin" suite "$tmp/ok.yaml" --out "$tmp/h/tiny" --no-progress >"$tmp/h.log" 2>&1 || { cat "$tmp/h.log"; fail "suite with records but no store failed"; }
grep -q "every cell has its record" "$tmp/h.log" || { cat "$tmp/h.log"; fail "fresh clone: the records were not kept"; }
[ ! -e "$tmp/h/store/checkpoints" ] || fail "fresh clone with every record: something was trained"
diff <(strip_records "$tmp/a/tiny/records") <(strip_records "$tmp/h/tiny/records") >/dev/null || fail "fresh clone: the records changed"
rm "$(ls "$tmp/h/tiny/records"/*.json | head -1)"
"$bin" suite "$tmp/ok.yaml" --out "$tmp/h/tiny" --no-progress >"$tmp/h2.log" 2>&1 || { cat "$tmp/h2.log"; fail "suite with one record missing and no store failed"; }
[ "$(grep -c "is redone" "$tmp/h2.log")" -eq 5 ] || { cat "$tmp/h2.log"; fail "fresh clone, one record missing: the other 5 were not redone"; }
ls "$tmp/h/store/checkpoints/PushCube/"*.ckpt >/dev/null 2>&1 || fail "fresh clone, one record missing: nothing was trained"
diff <(strip_records "$tmp/a/tiny/records") <(strip_records "$tmp/h/tiny/records") >/dev/null || fail "fresh clone: retrained records differ from the first run's"

# ---- reuse: another suite's records stand for this suite's same cells, with its store and
# without (a fresh clone), and only for them ----
suite "$tmp/reuse.yaml" "reuse: [tiny]"
sed -i 's/^name: tiny$/name: tiny2/; s/label: FP}/label: FP again}/' "$tmp/reuse.yaml"
"$bin" suite "$tmp/reuse.yaml" --out "$tmp/a/tiny2" --plan >"$tmp/r0.log" 2>&1 || { cat "$tmp/r0.log"; fail "reuse plan failed"; }
grep -q "reuse     6 cells' records" "$tmp/r0.log" && grep -q "evaluate  0 of 6 cells" "$tmp/r0.log" &&
  ! grep -q "^  train " "$tmp/r0.log" || { cat "$tmp/r0.log"; fail "reuse: the plan does not take the 6 records"; }
"$bin" suite "$tmp/reuse.yaml" --out "$tmp/a/tiny2" --no-progress >"$tmp/r1.log" 2>&1 || { cat "$tmp/r1.log"; fail "reuse run failed"; }
! grep -q "\] cell PushCube" "$tmp/r1.log" || { cat "$tmp/r1.log"; fail "reuse: a reused cell was evaluated"; }
python3 - "$tmp/a/tiny/records" "$tmp/a/tiny2/records" <<'PY' || fail "reuse: the records are not the source's under this suite's cell block"
import json, os, sys
src, dst = sys.argv[1:]
names = sorted(os.listdir(dst))
assert names == sorted(os.listdir(src)), names
for n in names:
    a, b = (json.load(open(os.path.join(d, n))) for d in (src, dst))
    assert b["cell"]["suite"] == "tiny2" and b["cell"]["label"] == "FP again", b["cell"]
    assert b["provenance"].pop("reused_from") == "tiny/records/" + n, b["provenance"]
    for k in set(a) | set(b):
        if k != "cell":
            assert a.get(k) == b.get(k), (n, k)
PY
grep -q "| FP again |" "$tmp/a/tiny2/tables.md" || fail "reuse: the tables do not show this suite's label"
mkdir -p "$tmp/r"
cp -r "$tmp/a/tiny" "$tmp/r/"
"$bin" suite "$tmp/reuse.yaml" --out "$tmp/r/tiny2" --no-progress >"$tmp/r2.log" 2>&1 || { cat "$tmp/r2.log"; fail "reuse without a store failed"; }
grep -q "every cell has its record" "$tmp/r2.log" && [ ! -e "$tmp/r/store/checkpoints" ] || { cat "$tmp/r2.log"; fail "reuse without a store: something was trained"; }
diff <(strip_records "$tmp/a/tiny2/records") <(strip_records "$tmp/r/tiny2/records") >/dev/null || fail "reuse without a store: other records"
sed 's/^name: tiny2$/name: tiny3/' "$tmp/reuse.yaml" >"$tmp/reuse3.yaml"
echo "train_seed: 7" >>"$tmp/reuse3.yaml"
"$bin" suite "$tmp/reuse3.yaml" --out "$tmp/r/tiny3" --plan >"$tmp/r3.log" 2>&1 || { cat "$tmp/r3.log"; fail "reuse plan (another seed) failed"; }
grep -q "evaluate  6 of 6 cells" "$tmp/r3.log" && ! grep -q "^  reuse " "$tmp/r3.log" || { cat "$tmp/r3.log"; fail "reuse: records of another training seed were taken"; }
suite "$tmp/reuse4.yaml" "reuse: [nope]"
expect_error 2 "reuse[0]: 'nope' is no results folder with records" suite "$tmp/reuse4.yaml" --out "$tmp/r/tiny4" --plan

# ---- two methods: the first is trained and evaluated before the second is trained ----
suite "$tmp/two.yaml"
sed -i 's/^  - {policy: fp, preset: quick, label: FP}$/  - {policy: fp, preset: quick, label: FP}\n  - {policy: dp, preset: quick, label: DP}/' "$tmp/two.yaml"
sed -i 's/^conditions: .*/conditions: [clean]/; s/^seeds: .*/seeds: [22]/' "$tmp/two.yaml"
"$bin" suite "$tmp/two.yaml" --out "$tmp/g/tiny" --store "$tmp/g/store" --no-progress >"$tmp/g.log" 2>&1 || { cat "$tmp/g.log"; fail "two-method suite failed"; }
order=$(grep -oE "\] (train PushCube (fp|dp)/|cell PushCube (fp|dp) )" "$tmp/g.log" |
  awk '{sub("/", "", $4); print $2 "-" $4}' | tr '\n' ' ')
[ "$order" = "train-fp cell-fp train-dp cell-dp " ] || { cat "$tmp/g.log"; fail "suite order is '$order', want each method trained then evaluated"; }

# ---- killed with SIGKILL after the first record, restarted (own store: trains again) ----
"$bin" suite "$tmp/ok.yaml" --out "$tmp/b/tiny" --no-progress >"$tmp/b.log" 2>&1 &
pid=$!
for _ in $(seq 1 1200); do
  ls "$tmp/b/tiny/records/"*.json >/dev/null 2>&1 && break
  kill -0 $pid 2>/dev/null || break
  sleep 0.05
done
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
before=$(ls "$tmp/b/tiny/records/" 2>/dev/null | grep -c '\.json$')
[ "$before" -lt 6 ] || echo "note: the run finished before the kill ($before records)"
"$bin" suite "$tmp/ok.yaml" --out "$tmp/b/tiny" --no-progress >"$tmp/b2.log" 2>&1 || { cat "$tmp/b2.log"; fail "restart failed"; }
grep -q "already done" "$tmp/b2.log" || fail "restart summary missing"
[ "$(ls "$tmp/b/tiny/records")" = "$(ls "$tmp/a/tiny/records")" ] || fail "record files differ after restart"
diff <(strip_records "$tmp/a/tiny/records") <(strip_records "$tmp/b/tiny/records") >/dev/null || fail "records differ after SIGKILL + restart"
ls "$tmp/b/tiny/records" | grep -q tmp && fail "a temporary record file was left"

# ---- tables: byte-identical when records are unchanged ----
cp "$tmp/a/tiny/tables.md" "$tmp/t1.md"
"$bin" tables --results "$tmp/a/tiny" >/dev/null || fail "tables failed"
cmp -s "$tmp/t1.md" "$tmp/a/tiny/tables.md" || fail "tables.md changed without record changes"

# ---- a record the plan does not name (copied in from elsewhere) is left out of the tables, and
# temporaries a killed write left are removed by the next run ----
cp "$tmp/a/tiny/records/PushCube__fp__clean__seed22.json" "$tmp/a/tiny/records/PushCube__fp__clean__seed99.json"
touch "$tmp/a/tiny/records/.PushCube__fp__clean__seed22.json.tmp-4194300" "$tmp/a/tiny/.tables.md.tmp-4194301"
"$bin" suite "$tmp/ok.yaml" --out "$tmp/a/tiny" --no-progress >"$tmp/foreign.log" 2>&1 || { cat "$tmp/foreign.log"; fail "suite with a foreign record failed"; }
grep -q "seed99.json' left out of the tables: its file name is not a cell of the plan" "$tmp/foreign.log" || { cat "$tmp/foreign.log"; fail "the foreign record was not named"; }
cmp -s "$tmp/t1.md" "$tmp/a/tiny/tables.md" || fail "a foreign record changed the tables"
[ -z "$(find "$tmp/a/tiny" -name '*.tmp-*')" ] || fail "temporaries of a killed write were left: $(find "$tmp/a/tiny" -name '*.tmp-*')"
rm "$tmp/a/tiny/records/PushCube__fp__clean__seed99.json"

# ---- a record from another checkpoint: rejected, nothing overwritten ----
rec=$(ls "$tmp/a/tiny/records"/*.json | head -1)
python3 - "$rec" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); j["checkpoint"]["hash"] = "fnv1a64:0000000000000000"; j["fingerprint"] = "0"
json.dump(j, open(sys.argv[1], "w"))
PY
sum=$(md5sum <"$rec")
expect_error 2 "$(basename "$rec")' does not match this suite" suite "$tmp/ok.yaml" --out "$tmp/a/tiny"
[ "$(md5sum <"$rec")" = "$sum" ] || fail "the mismatching record was overwritten"

# ---- eval: one cell reproduces the suite's record of it ----
ckpt=$(ls "$tmp/a/store/checkpoints/PushCube/"*.ckpt)
"$bin" eval --checkpoint "$ckpt" --task PushCube --condition green_light --seeds 42 --episodes 3 \
  --episode-steps 12 --out "$tmp/e.json" --no-progress >"$tmp/e.log" 2>&1 || { cat "$tmp/e.log"; fail "eval failed"; }
grep -q "seed 42: success" "$tmp/e.log" || fail "eval printed no summary line"
python3 - "$tmp/e.json" "$tmp/b/tiny/records/PushCube__fp__green_light__seed42.json" <<'PY' || fail "eval and suite disagree"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
ea = [(e["success_once"], e["normalized_return"]) for e in a["episodes"]]
eb = [(e["success_once"], e["normalized_return"]) for e in b["episodes"]]
sys.exit(0 if ea == eb else 1)
PY
# ---- plot: PNGs with gnuplot; without gnuplot one line saying so (exit 3) ----
"$bin" plot --results "$tmp/a/tiny" >/dev/null || fail "plot failed"
[ -s "$tmp/a/tiny/plots/table_tiny_clean.png" ] || fail "no bar chart"
mkdir -p "$tmp/nopath"
out=$(PATH="$tmp/nopath" "$bin" plot --results "$tmp/a/tiny" 2>&1 >/dev/null)
rc=$?
[ "$rc" -eq 3 ] && [ "$(wc -l <<<"$out")" -eq 1 ] && grep -q "gnuplot is not installed" <<<"$out" ||
  fail "plot without gnuplot: exit $rc, '$out'"
echo "eval CLI: ok"
