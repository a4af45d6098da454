#!/usr/bin/env bash
# Regenerate the committed gait_sim benchmark bags of bags/README.md (about 1 minute).
# Needs setup.bash sourced. Usage: bags/make_benchmark.sh [OUT_DIR]   (default: bags/)
# Same commands, same simulator version -> same bytes (the CDR is written with zeroed padding).
set -euo pipefail
OUT="${1:-$(dirname "${BASH_SOURCE[0]}")}"
mkdir -p "$OUT"
t() { gait_sim trial "$@"; }

# normal walking at three speeds, 100 Hz
t -o "$OUT/normal_v1.0_100hz.mcap" --scenario normal --speed 1.0 --rate 100 --duration 7 --seed 101
t -o "$OUT/normal_v1.2_100hz.mcap" --scenario normal --speed 1.2 --rate 100 --duration 7 --seed 102
t -o "$OUT/normal_v1.5_100hz.mcap" --scenario normal --speed 1.5 --rate 100 --duration 7 --seed 103

# slips at 1.2 m/s, 100 Hz: the patch lies under the 2nd heel strike after the 2nd toe-off
# of the slip side (mu 0.05: mu_s 0.08; mu 0.1: soap, mu_s 0.55, seed Table 2.1)
S="--scenario slip --speed 1.2 --rate 100 --slip-step 2"
t -o "$OUT/slip_mu0.05_recovered_left_100hz.mcap" $S --mu 0.05 --slip-side left --patch-length 0.4 --seed 201
# (0.65 m: with the session-7 gait the 0.6 m patch's 0.41 m slide is recovered)
t -o "$OUT/slip_mu0.05_fall_right_100hz.mcap" $S --mu 0.05 --slip-side right --patch-length 0.65 --seed 202
t -o "$OUT/slip_mu0.10_recovered_left_100hz.mcap" $S --mu 0.1 --slip-side left --patch-length 0.4 --seed 203
t -o "$OUT/slip_mu0.10_fall_left_100hz.mcap" $S --mu 0.1 --slip-side left --patch-length 0.6 --seed 204

# slips at 1 kHz (ground truth thinned to 200 Hz, events exact), one per leg
K="--scenario slip --speed 1.2 --rate 1000 --truth-rate 200 --slip-step 2"
t -o "$OUT/slip_mu0.05_recovered_right_1khz.mcap" $K --mu 0.05 --slip-side right --patch-length 0.4 --seed 301 --duration 3.4
t -o "$OUT/slip_mu0.10_fall_left_1khz.mcap" $K --mu 0.1 --slip-side left --patch-length 0.6 --seed 302

# ch. 6.5's recovered sequence S1 -> S3 -> S4 -> S2 -> S1 (docs/gait_sim.md, "Phase sequences"):
# 0.88 m/s, soapy patch mu_s 0.55 / mu_d 0.13 (with the session-7 gait the heel lands faster
# and the session-5 setting, 1.0 m/s / soap mu_d 0.1, slips at the heel strike), compensatory
# step with a softer swing hip (step_kp_hip 300; the default 900 lifts the slipped foot).
# Cut at 3.6 s
t -o "$OUT/slip_mu0.13_recovered_s3s4s2_left_100hz.mcap" --scenario slip --speed 0.88 --rate 100 --slip-step 2 --mu 0.13 --mu-static 0.55 --slip-side left --patch-length 0.45 --gait step_kp_hip=300 --duration 3.6 --seed 205
