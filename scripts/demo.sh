#!/usr/bin/env bash
# `make demo`: replay a simulated slip trial through the whole SlipGuard graph down to the
# (simulated) ROKAD on a virtual CAN bus, record every topic, and print a verdict + write a
# report. Expects setup.bash sourced (make demo does it).
#
#   scripts/demo.sh [TRIAL.mcap]      default: bags/demo_slip.mcap (simulated on first use)
#
# Output: results/demo/ (recorded.mcap, report.md, plots, metrics.json, logs).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"

TRIAL="${1:-bags/demo_slip.mcap}"
OUT="results/demo"
mkdir -p "$OUT" "$(dirname "$TRIAL")"
say() { printf '[demo] %s\n' "$*"; }

if [ ! -f "$TRIAL" ]; then
  say "simulating the slip trial $TRIAL (gait_sim: 1.2 m/s, right heel strike on a 0.25 m patch of mu = 0.05: a 3.3 cm slide, recovered)"
  gait_sim trial -o "$TRIAL" --scenario slip --slip-side right --mu 0.05 --patch-length 0.25 \
    --speed 1.2 --seed 3 --duration 6
fi

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap cleanup EXIT

rm -f "$OUT/recorded.mcap"
say "starting the graph (slip_pipeline launch full; log: $OUT/pipeline.log)"
slip_pipeline launch full >"$OUT/pipeline.log" 2>&1 &
pids+=($!)
# the pipeline's outputs and the ground truth (the raw sensor streams are in the trial bag)
slip_bag record -o "$OUT/recorded.mcap" --all \
  --exclude '^/(left|right)/(imu/(thigh|shank|heel)|shoe/(heel_wrench|forefoot_wrench|pressure$))' \
  >"$OUT/record.log" 2>&1 &
rec_pid=$!
pids+=("$rec_pid")

say "arming the ROKAD (service /rokad/arm)"
python3 - <<'EOF'
import sys, time
import rclpy
from slip_msgs.srv import RokadRequest

rclpy.init()
node = rclpy.create_node("slipguard_demo_arm")
client = node.create_client(RokadRequest, "/rokad/arm")
deadline = time.monotonic() + 90.0
result = None
while time.monotonic() < deadline:
    if not client.wait_for_service(timeout_sec=1.0):
        continue
    future = client.call_async(RokadRequest.Request(reason="make demo"))
    rclpy.spin_until_future_complete(node, future, timeout_sec=5.0)
    result = future.result()
    if result is not None and result.success:
        break
    time.sleep(0.5)
node.destroy_node()
rclpy.try_shutdown()
if result is None or not result.success:
    sys.exit(f"[demo] could not arm the ROKAD: {result.message if result else 'no answer from /rokad/arm'}")
print(f"[demo] ROKAD armed: {result.message}")
EOF

RATE="${SLIPGUARD_DEMO_RATE:-0.1}"
say "replaying $TRIAL at ${RATE}x with /clock (slip_bag play; waits for every subscriber)"
# 0.1x by default: 24 topics at 1 kHz in, ~15 out, ten Python processes on two cores (at
# 0.25x the graph fell behind and results varied from run to run);
# every algorithm runs on header stamps, so the replay rate does not change the results;
# keep-all: a subscriber that falls behind slows the player down instead of losing messages
slip_bag play "$TRIAL" --clock --rate "$RATE" --keep-all --wait-for-subscribers 1 --settle 1.0 -q
sleep 2
kill -INT "$rec_pid"
wait "$rec_pid" || true
cleanup
trap - EXIT

say "evaluating (slip_eval report -> $OUT)"
slip_eval report --recorded "$OUT/recorded.mcap" --truth "$TRIAL" --out "$OUT"
