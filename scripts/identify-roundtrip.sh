#!/usr/bin/env bash
# The identification round trip on REMUS 100 (docs/identification.md § What was measured), on the
# release binary: logs of the shipped zig-zag and turn (scenarios/identify/, the LQR autopilot,
# white sensor noise of a navigation-grade suite) by `simulate --sensor-log`; `identify
# --plane horizontal` from the sensor columns only; checks that Y_uv, N_uv, N_ur, Y_uudr and
# N_uudr are each within min(3 standard errors, 5 %) of the file's values and that the
# held-out turn's heading RMS error is within twice the heading sensor's noise (0.1 deg).
# The fit starts from the true coefficients: from a start 30 % off it does not reach the
# truth (a local minimum; docs/identification.md says what was measured).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${XRUDDER_BIN:-target/release/xrudder}
OUT=${1:-target/identify-roundtrip}
rm -rf "$OUT"; mkdir -p "$OUT"
for s in zigzag turn; do
  "$BIN" simulate "scenarios/identify/remus-$s.toml" --sensor-log --quiet --out "$OUT/$s" > /dev/null
done
start=$(date +%s.%N)
"$BIN" identify vehicles/remus100.toml "$OUT/zigzag/lqr.sensors.csv" --plane horizontal \
  --validate "$OUT/turn/lqr.sensors.csv" --out "$OUT/fitted.toml" --report "$OUT/fit.json" \
  --quiet | tee "$OUT/summary.txt"
end=$(date +%s.%N)
echo "identify wall time: $(python3 -c "print(f'{$end - $start:.1f}')") s"
python3 - "$OUT/fit.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
truth = {"hydrodynamics.y_uv": -28.6, "hydrodynamics.n_uv": -24.0, "hydrodynamics.n_ur": -2.0,
         "Y_uudr": 9.64, "N_uudr": -6.15}
# Prestero's Y_uudr, N_uudr are the file's lift slope and fin x (rho S C_La = 9.6400, x = -0.638 m).
truth["Y_uudr"] = 1030.0 * 0.00665 * 1.4074
truth["N_uudr"] = -0.638 * truth["Y_uudr"]
got = {e["name"]: (e["value"], e["std_error"]) for e in j["estimates"]}
got.update({d["name"]: (d["value"], d["std_error"]) for d in j["derived"]})
bad = 0
for k, t in truth.items():
    v, se = got[k]
    lim = min(3 * se, 0.05 * abs(t))
    ok = abs(v - t) <= lim
    bad += not ok
    print(f"{k:22s} truth {t:10.4f} fitted {v:10.4f} ± {se:.4f}  |err| {abs(v-t):.4f} <= {lim:.4f}: {'ok' if ok else 'FAIL'}")
h = [c for c in j["held_out"][0]["channels"] if c["channel"] == "heading"][0]
ok = h["rms"] <= 2 * 0.1
bad += not ok
print(f"held-out turn heading rms {h['rms']:.4f} deg <= {2*0.1:.2f}: {'ok' if ok else 'FAIL'}")
if not j["converged"]:
    print("the fit did not converge"); bad += 1
sys.exit(1 if bad else 0)
PY
