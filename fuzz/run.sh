#!/usr/bin/env bash
# Fuzz smoke run: each importer's fuzz target for SECONDS (default 60), seeded from the shared
# corpus ($RETARGET_CORPUS, default ../shared/corpus) and the project's own assets. New inputs
# go to fuzz/corpus/<target>/ (ignored by git); crashes to fuzz/artifacts/<target>/.
#   fuzz/run.sh            # every target, a minute each
#   fuzz/run.sh 600 bvh    # one target, ten minutes
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-60}"
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(bvh gltf fbx map_json manifest bml)
corpus="${RETARGET_CORPUS:-../shared/corpus}"
case "$corpus" in /*) ;; *) corpus="$(cd .. && cd "$corpus" 2>/dev/null && pwd || echo "$corpus")" ;; esac
seeds() {
  case "$1" in
    bvh) echo "$corpus/bvh" ;;
    gltf | fbx) echo "$corpus/models" ;;
    map_json) echo "seeds/map_json" ;;
    manifest) echo "../assets/behaviors/default" ;;
    bml) echo "seeds/bml" ;;
  esac
}
cargo +nightly fuzz build -O "${targets[@]/#/}" >/dev/null 2>&1 || cargo +nightly fuzz build -O
status=0
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  s="$(seeds "$t")"
  [ -d "$s" ] || s=""
  echo "== $t: ${secs}s (seeds: ${s:-none})"
  if ! cargo +nightly fuzz run -O "$t" "corpus/$t" $s -- \
      -max_total_time="$secs" -rss_limit_mb=2048 -max_len=4000000 -timeout=30 \
      -artifact_prefix="artifacts/$t/" -print_final_stats=1 2>&1 | tail -n 25 | grep -E "stat::number_of_executed_units|stat::peak_rss_mb|Done|ERROR|SUMMARY|panicked"; then
    :
  fi
  if ls "artifacts/$t"/* >/dev/null 2>&1; then
    echo "!! $t: crashes in fuzz/artifacts/$t/"
    status=1
  fi
done
exit $status
