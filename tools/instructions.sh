#!/usr/bin/env bash
# Instructions (callgrind) of three solves whose speed a refactoring must keep: the
# arm's case 1 with DI-CD and DC-CD at N = 50 and the 30-DOF reach. Instruction counts
# do not vary from run to run, so two builds can be compared on a busy machine.
#   tools/instructions.sh [BINARY]      (default target/release/motus)
# Prints the whole process's count and the count inside the NLP solver call
# (AutoSolver::solve), in millions.
set -euo pipefail
cd "$(dirname "$0")/.."
motus=${1:-target/release/motus}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() {
    local name=$1; shift
    valgrind --tool=callgrind --callgrind-out-file="$work/all.out" \
        "$motus" solve "$@" --quiet --output "$work/out" >/dev/null 2>&1 || true
    valgrind --tool=callgrind --callgrind-out-file="$work/solver.out" \
        --toggle-collect='*AutoSolver*as*NlpSolver*solve*' \
        "$motus" solve "$@" --quiet --output "$work/out" >/dev/null 2>&1 || true
    local all solver
    all=$(grep -m1 '^summary:' "$work/all.out" | awk '{print $2}')
    solver=$(grep -m1 '^summary:' "$work/solver.out" | awk '{print $2}')
    awk -v n="$name" -v a="$all" -v s="$solver" \
        'BEGIN { printf "%-16s process %9.3fe6   solver %9.3fe6\n", n, a / 1e6, s / 1e6 }'
}
run case1-di-cd-50 examples/arm/case1.toml --formulation di --discretization cd --intervals 50
run case1-dc-cd-50 examples/arm/case1.toml --formulation dc --discretization cd --intervals 50
run reach examples/upper-body/reach.toml
