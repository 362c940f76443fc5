#!/usr/bin/env bash
# Instruction budgets of the FMU (docs/benchmarks.md, "Instruction
# budgets"): builds the C master of this folder, unpacks target/fmu/TRMS.fmu
# (build it first: cargo fmu), and for every line of budgets.txt counts the
# instructions per communication step with callgrind as the difference
# between a run of 2T and one of T seconds (loading, instantiation and the
# first steps cancel). Prints a table and exits 1 if any count exceeds its
# budget. Needs valgrind (apt-get install -y valgrind) and a C compiler
# (CC, default cc).
#
# A budget of "-" only reports the count. `benches/budget/run.sh peer`
# compiles the naive RK4 C FMU of benches/peer and counts it with the same
# master and cases (benches/budget/peer.txt): the per-step figures the
# FMU is compared with in docs/benchmarks.md.
#
#   benches/budget/run.sh [FMU | peer] [BUDGETS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
fmu=${1:-$root/target/fmu/TRMS.fmu}
for tool in valgrind callgrind_annotate unzip; do
    command -v "$tool" >/dev/null || { echo "budget: $tool not found (apt-get install -y valgrind unzip)" >&2; exit 2; }
done
out=$root/target/budget
rm -rf "$out/fmu" && mkdir -p "$out/fmu"
if [[ $fmu == peer ]]; then
    budgets=${2:-$here/peer.txt}
    out=$out/peer
    rm -rf "$out/fmu" && mkdir -p "$out/fmu/binaries/linux64" "$out/fmu/resources"
    cp "$root/benches/peer/modelDescription.xml" "$out/fmu/"
    "${CC:-cc}" -O2 -shared -fPIC -o "$out/fmu/binaries/linux64/TRMS_RK4.so" "$root/benches/peer/trms_rk4.c" -lm
else
    budgets=${2:-$here/budgets.txt}
    [[ -f $fmu ]] || { echo "budget: $fmu not found (build it: cargo fmu)" >&2; exit 2; }
    unzip -q "$fmu" -d "$out/fmu"
fi
"${CC:-cc}" -O2 -o "$out/master" "$here/master.c" -ldl -lm
xml=$out/fmu/modelDescription.xml
guid=$(grep -o 'guid="[^"]*"' "$xml" | head -1 | cut -d'"' -f2)
id=$(grep -o '<CoSimulation[^>]*modelIdentifier="[^"]*"' "$xml" | grep -o 'modelIdentifier="[^"]*"' | cut -d'"' -f2)
vr() { grep -o "name=\"$1\" valueReference=\"[0-9]*\"" "$xml" | grep -o '[0-9]*"$' | tr -d '"' || true; }
args=("$out/fmu/binaries/linux64/$id.so" "$guid" "file://$out/fmu/resources" "$(vr Um)" "$(vr Ut)" "$(vr pitch)" "$(vr yaw)" "$(vr model)")
[[ -n ${args[7]} ]] || args[7]=0  # no parameter `model` (the peer): only full-* cases set it

# count CASE H T FUNCTION: instructions inside FUNCTION (inclusive) in a
# run of T seconds; FUNCTION "loop" is the master's whole loop.
declare -A cache
count() {
    local key="$1 $2 $3"
    if [[ -z ${cache[$key]+x} ]]; then
        local file="$out/callgrind.$1.$2.$3"
        valgrind --tool=callgrind --callgrind-out-file="$file" --toggle-collect=master_loop \
            "$out/master" "${args[@]}" "$1" "$2" "$3" >/dev/null 2>"$file.log" \
            || { echo "budget: the master failed on $key (see $file.log)" >&2; exit 1; }
        callgrind_annotate --inclusive=yes --threshold=100 "$file" >"$file.txt"
        cache[$key]=$file.txt
    fi
    local fn=$4
    [[ $fn == loop ]] && fn=master_loop
    awk -v fn="$fn" '$0 ~ ":"fn" \\[" { gsub(",", "", $1); print $1; found = 1; exit } END { if (!found) print 0 }' "${cache[$key]}"
}

printf '%-10s %6s %-12s %10s %10s  %s\n' case h what per-step budget result
status=0
while read -r kase h t what budget; do
    [[ -z $kase || $kase == \#* ]] && continue
    t2=$(awk -v t="$t" 'BEGIN { print 2 * t }')
    a=$(count "$kase" "$h" "$t" "$what")
    b=$(count "$kase" "$h" "$t2" "$what")
    per=$(awk -v a="$a" -v b="$b" -v h="$h" -v t="$t" 'BEGIN { printf "%.0f", (b - a) / (t / h) }')
    result=ok
    if [[ $budget == - ]]; then result=count
    elif (( per > budget )); then result=OVER; status=1; fi
    printf '%-10s %6s %-12s %10s %10s  %s\n' "$kase" "$h" "$what" "$per" "$budget" "$result"
done <"$budgets"
exit $status
