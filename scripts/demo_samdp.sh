#!/usr/bin/env bash
# The SA-MDP demo: the appendix's toy example solved exactly (table of the four policies of the
# erratum), then the V-tilde grid and its heatmaps (Figures 6-8). Run through `./sarl demo`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/out/samdp}"
SOLVE="$ROOT/.build/ws/devel/lib/sa_rl/samdp_solve"
MODEL="$ROOT/config/samdp/toy3.yaml"
mkdir -p "$OUT"

echo "== The toy SA-MDP of Appendix A (config/samdp/toy3.yaml) =="
printf '%-12s %-16s %-26s %-26s %s\n' policy "(p11,p21,p31)" "V (S1, S2, S3)" "V_adv (S1, S2, S3)" "nu* (S1, S2, S3)"
for name in mdp_optimal uniform always_a1 always_a2; do
  json="$("$SOLVE" --model "$MODEL" --policy "$ROOT/config/samdp/toy3_policies/$name.yaml" --json)"
  /usr/bin/python3 - "$name" "$json" <<'PY'
import json, sys
name, j = sys.argv[1], json.loads(sys.argv[2])
states = list(j["V"])
p = "(" + ", ".join(f"{j['policy'][s][0]:g}" for s in states) + ")"
fmt = lambda d: ", ".join(f"{d[s]:7.2f}" for s in states)
print(f"{name:<12} {p:<16} {fmt(j['V']):<26} {fmt(j['V_adv']):<26} {', '.join(j['adversary'][s] for s in states)}")
PY
done
echo
echo "== Optimal policy of the plain MDP =="
"$SOLVE" --model "$MODEL"
echo
echo "== V-tilde grid (3 x 101 x 101 policies) =="
start_ns=$(date +%s%N)
"$SOLVE" --model "$MODEL" --grid "$OUT/samdp_grid.csv" --json >/dev/null
echo "grid: $OUT/samdp_grid.csv ($(($(wc -l <"$OUT/samdp_grid.csv") - 1)) policies, $(( ($(date +%s%N) - start_ns) / 1000000 )) ms)"
/usr/bin/python3 "$ROOT/scripts/plot_samdp.py" "$OUT/samdp_grid.csv" "$OUT"
