#!/usr/bin/env bash
# Fuzz runs under AddressSanitizer (cargo-fuzz's default), for a time or an execution count:
#   fuzz/run.sh                    # every target, a minute each
#   fuzz/run.sh 600 bvh            # one target, ten minutes
#   fuzz/run.sh -n 10000000 gltf   # one target, ten million executions (the issue-20 depth)
# Seeds: the small hand-made ones in fuzz/seeds/<target>/ (one feature each; written by
# `cargo run -p retarget-core --example fuzz_seeds -- fuzz/seeds`) and, for bvh, gltf and fbx,
# the shared corpus ($RETARGET_CORPUS, default ../shared/corpus), read at most 64 kB of each so
# mutations stay fast. The working corpus grows in fuzz/corpus/<target>/ and is minimised
# (`cargo fuzz cmin`) before each run; crashes go to fuzz/artifacts/<target>/ (both ignored by
# git). Each run prints its executions, executions per second and coverage (libFuzzer's `cov`).
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
set -euo pipefail
cd "$(dirname "$0")"
limit=(-max_total_time=60)
case "${1:-}" in
  -n) limit=(-runs="$2"); shift 2 ;;
  '' | -*) ;;
  *) limit=(-max_total_time="$1"); shift ;;
esac
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(bvh gltf fbx bvh_structured gltf_structured fbx_structured draco meshopt map_json manifest bml)
corpus="${RETARGET_CORPUS:-../shared/corpus}"
case "$corpus" in /*) ;; *) corpus="$(cd .. && cd "$corpus" 2>/dev/null && pwd || echo "$corpus")" ;; esac
seeds() {
  case "$1" in
    bvh) echo "seeds/bvh $corpus/bvh" ;;
    gltf) echo "seeds/gltf $corpus/models $corpus/characters" ;;
    fbx) echo "seeds/fbx $corpus/models" ;;
    manifest) echo "../assets/behaviors/default" ;;
    *) echo "seeds/$1" ;;
  esac
}
cargo +nightly fuzz build -O "${targets[@]}" >/dev/null 2>&1 || cargo +nightly fuzz build -O
status=0
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  dirs=()
  for d in $(seeds "$t"); do [ -d "$d" ] && dirs+=("$d"); done
  if [ -n "$(ls -A "corpus/$t")" ]; then
    cargo +nightly fuzz cmin -O "$t" "corpus/$t" -- -max_len=65536 >/dev/null 2>&1 || true
  fi
  echo "== $t: ${limit[*]} (seeds: ${dirs[*]:-none})"
  cargo +nightly fuzz run -O "$t" "corpus/$t" "${dirs[@]}" -- \
      "${limit[@]}" -rss_limit_mb=2048 -max_len=65536 -timeout=30 \
      -artifact_prefix="artifacts/$t/" -print_final_stats=1 2>&1 |
    grep -E "^#[0-9]+.*(DONE|pulse)|stat::number_of_executed_units|stat::average_exec_per_sec|stat::peak_rss_mb|ERROR|SUMMARY|panicked" |
    tail -n 6 || true
  if ls "artifacts/$t"/* >/dev/null 2>&1; then
    echo "!! $t: crashes in fuzz/artifacts/$t/"
    status=1
  fi
done
exit $status
