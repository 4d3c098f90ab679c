#!/usr/bin/env bash
# CLI test of `mtpbench render`: outputs on success; one-line errors and exit codes on failure
# (no EGL device -> 3, bad input -> 2). Usage: render_cli_test.sh path/to/mtpbench
set -u
bin="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check_error() {  # name expected_rc pattern -- command...
  local name=$1 want=$2 pattern=$3
  shift 4
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  local lines
  lines=$(wc -l <"$tmp/err")
  if [ "$rc" -ne "$want" ]; then echo "FAIL $name: exit $rc, want $want"; cat "$tmp/err"; fail=1; fi
  if [ "$lines" -ne 1 ]; then echo "FAIL $name: $lines stderr lines, want 1"; cat "$tmp/err"; fail=1; fi
  if ! grep -q -- "$pattern" "$tmp/err"; then echo "FAIL $name: stderr lacks '$pattern'"; cat "$tmp/err"; fail=1; fi
}

check_error no_egl 3 "no EGL device" -- env MTP_EGL_DEVICE=none "$bin" --log-level off render --scene default --seed 0 --out "$tmp/x.png"
check_error bad_condition 2 "unknown condition 'fog'" -- "$bin" --log-level off render --task PushCube --seed 0 --condition fog --out "$tmp/x.png"
check_error bad_camera 2 "camera" -- "$bin" --log-level off render --scene default --seed 0 --camera side --out "$tmp/x.png"
check_error neither 2 "exactly one of --task" -- "$bin" --log-level off render --seed 0 --out "$tmp/x.png"

# Success: RGB, depth, segmentation and ground-truth flow files of the expected formats.
if ! "$bin" --log-level off render --scene default --seed 1 --condition static_distractors --at-step 2 \
    --out "$tmp/rgb.png" --depth "$tmp/d.png" --seg "$tmp/s.png" --flow-gt "$tmp/f.flo" 2>"$tmp/err"; then
  echo "FAIL render: nonzero exit"; cat "$tmp/err"; fail=1
fi
for f in rgb.png d.png s.png; do
  if [ "$(head -c 4 "$tmp/$f" | tail -c 3)" != "PNG" ]; then echo "FAIL render: $f is not a PNG"; fail=1; fi
done
if [ "$(head -c 4 "$tmp/f.flo")" != "PIEH" ]; then echo "FAIL render: f.flo lacks the PIEH magic"; fail=1; fi
size=$(stat -c %s "$tmp/f.flo" 2>/dev/null || echo 0)
if [ "$size" -ne $((12 + 128 * 128 * 8)) ]; then echo "FAIL render: f.flo has $size bytes"; fail=1; fi

# Videos are H.264 (what browsers and players decode), one frame per control step and the first.
if ! "$bin" --log-level off video --task PushCube --seed 1 --extra-steps 0 --out "$tmp/v.mp4" >"$tmp/out" 2>"$tmp/err"; then
  echo "FAIL video: nonzero exit"; cat "$tmp/err"; fail=1
fi
probe=$(ffprobe -v error -select_streams v:0 -count_frames -show_entries stream=codec_name,pix_fmt,nb_read_frames -of csv=p=0 "$tmp/v.mp4" 2>&1)
case "$probe" in
  h264,yuv420p,[1-9]*) ;;
  *) echo "FAIL video: ffprobe says '$probe', want h264,yuv420p,<frames>"; fail=1 ;;
esac

[ "$fail" -eq 0 ] && echo "render CLI: all checks passed"
exit "$fail"
