#!/usr/bin/env bash
# CLI checks of `mtpbench train` ($1 = the mtpbench binary): --help lists every registered policy
# and variant; bad input exits 2 with one line "error: ..." naming the problem, and writes nothing.
set -u
bin="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$(dirname "$0")/cli_lib.sh"

help=$("$bin" train --help) || fail "train --help exited non-zero"
for p in dp fp dp_single_obs fp_single_obs dp_multi_obs fp_multi_obs; do
  grep -qw "$p" <<<"$help" || fail "train --help does not list $p"
done
for p in paper cpu quick; do grep -qw "$p" <<<"$help" || fail "train --help does not list preset $p"; done
list=$("$bin" train --list) || fail "train --list exited non-zero"
for p in dp fp mtp mtp_concat mtp_average mtp_cross_attention mtp_t2 mtp_t4 mtp_t6 mtp_gt mtp_tvl1 \
  mtp_dis dp_two_stream fp_two_stream; do
  grep -qE "^  $p +[A-Z]" <<<"$list" || fail "train --list does not describe $p"
done

common=(--task PushCube --out "$tmp/a.ckpt")
expect_error 2 "--data is required" train --policy dp --task PushCube --out "$tmp/a.ckpt"
expect_error 2 "unknown policy 'xx'" train --policy xx --data "$tmp" "${common[@]}"
expect_error 2 "unknown preset 'fast'" train --policy dp --preset fast --data "$tmp" "${common[@]}"
expect_error 2 "holds no trajectory" train --policy dp --data "$tmp" "${common[@]}"
expect_error 2 "does not exist" train --policy dp --data "$tmp/none" "${common[@]}"
printf 'train: {lrate: 1}\n' >"$tmp/bad.yaml"
expect_error 2 "train.lrate" train --policy dp --config "$tmp/bad.yaml" --data "$tmp" "${common[@]}"
printf 'unet: {down_dims: [64, 100]}\n' >"$tmp/bad2.yaml"
expect_error 2 "unet.down_dims" train --policy dp --config "$tmp/bad2.yaml" --data "$tmp" "${common[@]}"
expect_error 2 "device" train --policy dp --device tpu --data "$tmp" "${common[@]}"
# A corrupt dataset file is bad input, reported naming the file.
echo "not hdf5" >"$tmp/trajectory.rgb.pd_ee_delta_pos.bullet.h5"
expect_error 2 "trajectory.rgb.pd_ee_delta_pos.bullet.h5" train --policy dp --data "$tmp" "${common[@]}"
[ ! -e "$tmp/a.ckpt" ] || fail "a checkpoint was written after bad input"
# A given --iterations below 1 is refused (the preset's value used to replace it silently).
expect_error 2 "--iterations must be >= 1, got 0" train --policy dp --iterations 0 --data "$tmp" "${common[@]}"
expect_error 2 "--iterations must be >= 1, got -5" train --policy dp --iterations -5 --data "$tmp" "${common[@]}"
# An existing --out is kept unless --resume or --force says what to do with it.
echo "finished run" >"$tmp/done.ckpt"
expect_error 2 "exists: pass --resume" train --policy dp --data "$tmp" --task PushCube --out "$tmp/done.ckpt"
expect_error 2 "exclude each other" train --policy dp --data "$tmp" --task PushCube --out "$tmp/done.ckpt" --resume --force
[ "$(cat "$tmp/done.ckpt")" = "finished run" ] || fail "an existing checkpoint was overwritten"
# profile --train: the trainer's step per stage and pass, with FLOPs where it multiplies.
out=$("$bin" profile --train --policy fp --preset quick --task PushCube --steps 2 --warmup 1) ||
  fail "profile --train exited non-zero"
for row in "| spatial_encoder | forward |" "| unet | backward |" "| optimizer | forward |" "**step**"; do
  grep -qF "$row" <<<"$out" || fail "profile --train has no row '$row': $out"
done
gflop=$(grep -F "| unet | backward |" <<<"$out" | awk -F'|' '{print $6}')
awk -v g="$gflop" 'BEGIN { exit !(g > 0) }' || fail "the U-Net's backward counts no FLOPs: $gflop"
expect_error 2 "need --train" profile --policy fp --task PushCube --by-shape
expect_error 2 "takes --policy, not --checkpoint" profile --train --checkpoint "$tmp/a.ckpt" --task PushCube
echo "train CLI: ok"
