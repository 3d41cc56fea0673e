#!/usr/bin/env bash
# deploy/msact-stack finds the build's msact-stack and its stacks, says what to do when there
# is none; deploy/setup-network prints the two-host URL; `systemd` writes units a user installs.
set -euo pipefail
ROOT="$1"
export MSACT_BUILD_DIR="$2"
SCRATCH="$(mktemp -d)"
trap 'rm -rf "$SCRATCH"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

list=$("$ROOT/deploy/msact-stack" list)
for stack in sim-eval sim-record real-teleop-record real-teleop-browser real-policy; do
  grep -q "^$stack: " <<<"$list" || fail "msact-stack list does not show $stack: $list"
  # Every stack serves the live view.
  MSACT_CHECKPOINT=/srv/ckpt "$ROOT/deploy/msact-stack" up "$stack" --dry-run --run-dir "$SCRATCH/run" \
    | grep -q "^  viewer .*msact-viewer --listen" || fail "$stack starts no viewer"
done
dry=$("$ROOT/deploy/msact-stack" up sim-record --dry-run --run-dir "$SCRATCH/run")
grep -q "teleop \[any, heartbeat msact-sim-scripted-teleop, restart never\]" <<<"$dry" \
  || fail "dry run: $dry"
dry=$(MSACT_ROLE=control-pc "$ROOT/deploy/msact-stack" up real-policy --dry-run --run-dir "$SCRATCH/run")
grep -q "config/camera/aloha_v4l2.json" <<<"$dry" || fail "MSACT_ROOT not expanded: $dry"
if grep -q "^  policy " <<<"$dry"; then fail "the control PC runs the policy: $dry"; fi
if env -u MSACT_CHECKPOINT "$ROOT/deploy/msact-stack" up real-policy --role gpu-host --dry-run \
    --run-dir "$SCRATCH/run" >"$SCRATCH/out" 2>&1; then
  fail "real-policy on the GPU host started without MSACT_CHECKPOINT"
fi
grep -q "MSACT_CHECKPOINT is not set" "$SCRATCH/out" || fail "$(cat "$SCRATCH/out")"

MSACT_CHECKPOINT=/srv/ckpt "$ROOT/deploy/msact-stack" systemd real-policy --role gpu-host \
  --run-dir "$SCRATCH/run" --output-dir "$SCRATCH/units" >"$SCRATCH/out"
unit="$SCRATCH/units/msact-real-policy-gpu-host.service"
[[ -f "$unit" && -f "$SCRATCH/units/msact-network.service" ]] || fail "units: $(cat "$SCRATCH/out")"
grep -q '^Environment=MSACT_CHECKPOINT=/srv/ckpt$' "$unit" || fail "checkpoint not baked in: $(cat "$unit")"
grep -q '^ExecStart=.*/msact-stack up .*/deploy/stacks/real-policy.toml .*--role gpu-host' "$unit" \
  || fail "ExecStart: $(cat "$unit")"
grep -q "systemctl enable --now msact-real-policy-gpu-host.service" "$SCRATCH/out" \
  || fail "no install line: $(cat "$SCRATCH/out")"
if command -v systemd-analyze >/dev/null; then
  systemd-analyze verify "$unit" "$SCRATCH/units/msact-network.service" 2>&1 | grep -v "^$" || true
fi

"$ROOT/deploy/setup-network" --print-url | grep -q 'LCM_DEFAULT_URL="udpm://239.255.76.67:7667?ttl=1' \
  || fail "setup-network --print-url"

if MSACT_BUILD_DIR="$SCRATCH/none" PATH=/usr/bin:/bin "$ROOT/deploy/msact-stack" list \
    >"$SCRATCH/out" 2>&1; then
  fail "ran without a build"
fi
grep -q "not built" "$SCRATCH/out" || fail "$(cat "$SCRATCH/out")"
echo "deploy/msact-stack and deploy/setup-network work"
