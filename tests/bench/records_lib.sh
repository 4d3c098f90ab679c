# Sourced by the CLI tests that compare the evaluation records of two runs.

# strip_records DIR: one line per record file of DIR ("name json"), without the fields that
# differ between two runs of the same suite: provenance (date, host), wall times, and the
# checkpoint hash and fingerprint (each run trains its own checkpoint: the same weights, but the
# files' bytes differ between two trainings).
strip_records() {
  python3 - "$1" <<'PY'
import json, os, sys
d = sys.argv[1]
for f in sorted(os.listdir(d)):
    j = json.load(open(os.path.join(d, f)))
    j.pop("provenance")
    j.pop("checkpoint")
    j.pop("fingerprint")
    for e in j["episodes"]:
        e.pop("wall_seconds")
    print(f, json.dumps(j, sort_keys=True))
PY
}
